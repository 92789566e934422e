// Every synthetic action: plausible, deterministic, 2-10 s, three different descriptions that
// say what the motion shows, and the contacts the action is about (hands meet for a handshake,
// the partner is pushed back, the carried person's feet leave the floor, ...).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "interact2ar/data/interx.h"
#include "interact2ar/synth/actions.h"
#include "interact2ar/synth/choreography.h"
#include "interact2ar/synth/plausibility.h"

namespace interact2ar::synth {
namespace {

constexpr double kFps = 30.0;

struct Cast {
  std::vector<WorldPose> actor, reactor;
  SynthSequence seq;
};

Cast cast(int64_t action, uint64_t seed) {
  static const Rig rig;
  Cast c;
  c.seq = choreograph(rig, action, seed, kFps);
  const int a = c.seq.parameters.at("actor") == "P1" ? 0 : 1;
  c.actor = world_poses(rig, c.seq.people[static_cast<size_t>(a)]);
  c.reactor = world_poses(rig, c.seq.people[static_cast<size_t>(1 - a)]);
  return c;
}

double min_distance(const std::vector<WorldPose>& p, int64_t i, const std::vector<WorldPose>& q, int64_t j) {
  double d = 1e9;
  for (size_t t = 0; t < p.size(); ++t) d = std::min(d, (p[t].position[static_cast<size_t>(i)] - q[t].position[static_cast<size_t>(j)]).norm());
  return d;
}

bool any_text_has(const SynthSequence& s, const std::string& needle) {
  return std::any_of(s.texts.begin(), s.texts.end(), [&](const std::string& t) { return t.find(needle) != std::string::npos; });
}

TEST(SynthActions, EveryActionIsPlausibleDeterministicAndDescribed) {
  const Rig rig;
  int first_try = 0, total = 0;
  for (int64_t a = 0; a < kSynthActions; ++a) {
    bool any_ok = false;
    for (uint64_t seed = 0; seed < 4; ++seed) {
      const SynthSequence s = choreograph(rig, a, 100 + seed, kFps);
      ASSERT_EQ(s.people[0].size(), s.people[1].size());
      EXPECT_GE(s.people[0].size(), 60u) << "action " << a;   // >= 2 s
      EXPECT_LE(s.people[0].size(), 300u) << "action " << a;  // <= 10 s
      ASSERT_EQ(s.texts.size(), 3u);
      EXPECT_EQ(std::set<std::string>(s.texts.begin(), s.texts.end()).size(), 3u) << s.texts[0];
      for (const std::string& t : s.texts) {
        EXPECT_EQ(t.find('{'), std::string::npos) << t;
        EXPECT_TRUE(std::isupper(static_cast<unsigned char>(t[0]))) << t;
        EXPECT_EQ(t.back(), '.') << t;
      }
      const auto v = measure_plausibility(rig, {s.people[0], s.people[1]}, kFps).violations(PlausibilityLimits{}, s.min_pelvis_distance);
      first_try += v.empty() ? 1 : 0;
      any_ok = any_ok || v.empty();
      ++total;
    }
    EXPECT_TRUE(any_ok) << data::interx_actions()[static_cast<size_t>(a)] << " never passed the plausibility checks";
  }
  // The generator redraws implausible choreographies; they must stay the exception.
  EXPECT_GE(first_try, total * 85 / 100) << first_try << " of " << total;
}

TEST(SynthActions, SameSeedSameSequenceOtherSeedOtherSequence) {
  const Rig rig;
  const SynthSequence a = choreograph(rig, 1, 42), b = choreograph(rig, 1, 42), c = choreograph(rig, 1, 43);
  ASSERT_EQ(a.people[0].size(), b.people[0].size());
  for (size_t t = 0; t < a.people[0].size(); ++t) {
    EXPECT_EQ(a.people[1][t].trans.x, b.people[1][t].trans.x);
    EXPECT_EQ(a.people[0][t].local[21].w, b.people[0][t].local[21].w);
  }
  EXPECT_EQ(a.texts, b.texts);
  EXPECT_TRUE(a.people[0].size() != c.people[0].size() || a.people[0][0].trans.x != c.people[0][0].trans.x);
  EXPECT_THROW(choreograph(rig, 40, 1), DataError);
  EXPECT_THROW(choreograph(rig, -1, 1), DataError);
}

TEST(SynthActions, HandshakeHandsMeetAndHighFiveHandsMeetAboveTheShoulders) {
  for (uint64_t seed = 0; seed < 3; ++seed) {
    const Cast h = cast(1, seed);
    const int64_t w = h.seq.parameters.at("side") == "left" ? 20 : 21;
    EXPECT_LT(min_distance(h.actor, w, h.reactor, w), 0.12) << "seed " << seed;
    EXPECT_EQ(any_text_has(h.seq, "left hands"), w == 20);
  }
  const Cast f = cast(16, 3);
  double best = 1e9;
  for (size_t t = 0; t < f.actor.size(); ++t) {
    for (int64_t i : {20, 21}) {
      for (int64_t j : {20, 21}) {
        const double d = (f.actor[t].position[static_cast<size_t>(i)] - f.reactor[t].position[static_cast<size_t>(j)]).norm();
        if (d < best && f.actor[t].position[static_cast<size_t>(i)].y > f.actor[t].position[17].y) best = d;
      }
    }
  }
  EXPECT_LT(best, 0.12);
}

TEST(SynthActions, HugWrapsTheArmsAroundThePartner) {
  const Cast h = cast(0, 5);
  EXPECT_LT(min_distance(h.actor, 20, h.reactor, 9), 0.25);
  EXPECT_LT(min_distance(h.actor, 21, h.reactor, 9), 0.25);
  EXPECT_LT(min_distance(h.reactor, 20, h.actor, 6), 0.25);
}

TEST(SynthActions, PushMovesThePartnerBackAndKnockOverPutsThemOnTheFloor) {
  const Cast p = cast(7, 2);
  // The reactor only moves when pushed: away from the actor.
  const Vec3 moved = p.reactor.back().position[0] - p.reactor.front().position[0];
  const Vec3 away = p.reactor.front().position[0] - p.actor.back().position[0];
  EXPECT_GT(std::hypot(moved.x, moved.z), 0.3);
  EXPECT_GT(moved.x * away.x + moved.z * away.z, 0.0);
  const Cast k = cast(14, 2);
  EXPECT_LT(k.reactor.back().position[0].y, 0.3);   // sitting on the floor
  EXPECT_GT(k.reactor.front().position[0].y, 0.85);  // stood before
}

TEST(SynthActions, HelpUpBringsTheSittingPartnerToTheirFeet) {
  const Cast h = cast(35, 4);
  EXPECT_LT(h.reactor.front().position[0].y, 0.3);
  EXPECT_GT(h.reactor.back().position[0].y, 0.85);
  const int64_t w = h.seq.parameters.at("side") == "left" ? 20 : 21;
  EXPECT_LT(min_distance(h.actor, w, h.reactor, w == 20 ? 21 : 20), 0.12);  // hands clasp
}

TEST(SynthActions, CarryOnBackLiftsTheCarriedFeetOffTheFloor) {
  const Cast c = cast(25, 1);
  const WorldPose& a = c.actor.back();
  const WorldPose& r = c.reactor.back();
  EXPECT_GT(std::min(a.position[7].y, a.position[8].y), 0.2);
  EXPECT_GT(a.position[0].y, r.position[0].y);
  const Vec3 carried = a.position[0] - c.actor.front().position[0];
  EXPECT_GT(std::hypot(carried.x, carried.z), 1.0);  // carried along, not just standing behind
}

TEST(SynthActions, KickAndStepOnFootUseTheLeg) {
  const Cast k = cast(5, 0);
  const int64_t ankle = k.seq.parameters.at("side") == "left" ? 7 : 8;
  double top = 0;
  for (const WorldPose& w : k.actor) top = std::max(top, w.position[static_cast<size_t>(ankle)].y);
  EXPECT_GT(top, 0.3);
  const Cast s = cast(15, 0);
  const int64_t mine = s.seq.parameters.at("side") == "left" ? 7 : 8, theirs = mine == 7 ? 11 : 10;
  double closest = 1e9;
  for (size_t t = 0; t < s.actor.size(); ++t) {
    const Vec3 d = s.actor[t].position[static_cast<size_t>(mine)] - s.reactor[t].position[static_cast<size_t>(theirs)];
    if (s.actor[t].position[static_cast<size_t>(mine)].y > 0.1) closest = std::min(closest, std::hypot(d.x, d.z));
  }
  EXPECT_LT(closest, 0.1);
}

TEST(SynthActions, WaveUsesTheHandTheTextNames) {
  for (uint64_t seed = 0; seed < 6; ++seed) {
    const Cast w = cast(2, seed);
    const bool left = w.seq.parameters.at("side") == "left";
    double up[2] = {-1e9, -1e9};
    for (const WorldPose& p : w.actor) {
      up[0] = std::max(up[0], p.position[20].y - p.position[15].y);
      up[1] = std::max(up[1], p.position[21].y - p.position[15].y);
    }
    EXPECT_GT(up[left ? 0 : 1], 0.0) << "the waving hand goes above the head";
    EXPECT_LT(up[left ? 1 : 0], -0.3) << "the other hand stays down";
    EXPECT_TRUE(any_text_has(w.seq, left ? "left hand" : "right hand"));
  }
}

TEST(SynthActions, RockPaperScissorsTextNamesTheShownHands) {
  for (uint64_t seed = 0; seed < 4; ++seed) {
    const Cast r = cast(20, seed);
    const auto& g = r.seq.parameters.at("gestures");
    EXPECT_TRUE(any_text_has(r.seq, "shows " + g[0].get<std::string>()));
    EXPECT_TRUE(any_text_has(r.seq, "shows " + g[1].get<std::string>()));
  }
}

TEST(SynthActions, MinimumPelvisDistancesAreDocumentedPerAction) {
  EXPECT_DOUBLE_EQ(synth_min_pelvis_distance(1), 0.3);
  EXPECT_LT(synth_min_pelvis_distance(25), synth_min_pelvis_distance(0));  // carrying is closest
  for (int64_t a = 0; a < kSynthActions; ++a) EXPECT_GT(synth_min_pelvis_distance(a), 0.0);
}

}  // namespace
}  // namespace interact2ar::synth

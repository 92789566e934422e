#include "interact2ar/synth/actions.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <stdexcept>

#include "interact2ar/errors.h"
#include "interact2ar/synth/choreography.h"

namespace interact2ar::synth {

namespace {

constexpr double kPi = 3.14159265358979323846;
using World = std::shared_ptr<const std::vector<WorldPose>>;
using Target = std::function<Vec3(double)>;

// Everything one choreography draws and builds. `a` is the actor, `b` the reactor; which of
// them is P1 is drawn at the end.
struct Scene {
  Scene(const Rig& r, double f, uint64_t seed)
      : rig(r), fps(f), rng(seed), a(r, f, 0, 0, 0), b(r, f, 0, 2, kPi) {}

  const Rig& rig;
  double fps;
  std::mt19937_64 rng;
  Track a, b;
  GaitOptions gait_a, gait_b;
  Side side = Side::kRight;  // the actor's hand or leg
  int reps = 1;
  double tempo = 1.0;        // gestures take (nominal duration) / tempo
  std::vector<std::string> templates;  // three descriptions with {slots} filled from `words`
  std::map<std::string, std::string> words;
  nlohmann::json params = nlohmann::json::object();

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
  bool chance(double p) { return uniform(0, 1) < p; }
  template <typename T>
  const T& pick(const std::vector<T>& v) { return v[static_cast<size_t>(integer(0, static_cast<int>(v.size()) - 1))]; }
  double d(double seconds) const { return seconds / tempo; }

  World snap(const Track& t) const { return std::make_shared<const std::vector<WorldPose>>(world_poses(rig, t.frames())); }
  void finish(double end) {
    a.hold_until(end);
    b.hold_until(end);
  }
  void reach(Track& who, const Reach& r) { apply_reach(rig, who.frames(), r, fps); }
};

// A point of a person's body (body_point) over time.
Target on(const World& w, double fps, int64_t j, const Vec3& offset = {}) {
  return [w, fps, j, offset](double t) { return body_point(at_time(*w, t, fps), j, offset); };
}
Target midpoint(Target p, Target q, const Vec3& shift = {}) {
  return [p, q, shift](double t) { return (p(t) + q(t)) * 0.5 + shift; };
}
Target offset_by(Target p, const Vec3& shift) {
  return [p, shift](double t) { return p(t) + shift; };
}
// A body direction (x left, y up, z forward) of a person at time t, in the world.
Vec3 direction(const World& w, double fps, double t, const Vec3& body) {
  const BodyFrame f = body_frame(at_time(*w, t, fps));
  return f.left * body.x + f.up * body.y + f.forward * body.z;
}
// Mirrors a body offset to the given side: +x means "towards that side".
Vec3 sided(Side s, const Vec3& v) { return {v.x * side_sign(s), v.y, v.z}; }

Reach make_reach(Side side, const Envelope& e, Target target, const std::string& contact_shape) {
  Reach r;
  r.side = side;
  r.start = e.start;
  r.arrive = e.arrive;
  r.leave = e.leave;
  r.end = e.end;
  r.target = std::move(target);
  r.shape_contact = hand_shape(contact_shape);
  return r;
}

// A gesture through several held targets: from the pose's own hand position to the first key
// over `lead` seconds, eased from key to key (the hand shape too), back over `tail`.
struct Key {
  double t;
  Target target;
  std::string shape;
};
Reach keyed_reach(Side side, const std::vector<Key>& keys, double lead, double tail) {
  std::vector<HandShape> shapes;
  for (const Key& k : keys) shapes.push_back(hand_shape(k.shape));
  auto segment = [keys](double t, double* u) {
    size_t i = 0;
    while (i + 1 < keys.size() && t >= keys[i + 1].t) ++i;
    *u = i + 1 < keys.size() ? smoothstep((t - keys[i].t) / std::max(keys[i + 1].t - keys[i].t, 1e-9)) : 0.0;
    return i;
  };
  Reach r = make_reach(side, {keys.front().t - lead, keys.front().t, keys.back().t, keys.back().t + tail}, nullptr, keys.front().shape);
  r.target = [keys, segment](double t) {
    double u;
    const size_t i = segment(t, &u);
    const Vec3 a = keys[i].target(t);
    return u > 0 ? a + (keys[i + 1].target(t) - a) * u : a;
  };
  r.shape_path = [shapes, segment](double t) {
    double u;
    const size_t i = segment(t, &u);
    return u > 0 ? blend(shapes[i], shapes[i + 1], u) : shapes[i];
  };
  return r;
}

std::string side_word(Side s) { return s == Side::kLeft ? "left" : "right"; }
std::string times_word(int n) {
  static const char* words[] = {"no times", "once", "twice", "three times", "four times", "five times", "six times"};
  return n >= 0 && n <= 6 ? words[n] : std::to_string(n) + " times";
}

// The reactor turns to face the actor if it does not already (the reactor's yaw is jittered).
void face_partner(Scene& s, Track& who, const Track& partner) {
  const double want = heading_towards(who.x(), who.z(), partner.x(), partner.z());
  if (std::abs(wrap_angle(want - who.yaw())) > 0.15) who.turn_to(want, s.gait_b);
}

// The actor walks to `stop` metres from the reactor (pelvis to pelvis) and faces them; the
// reactor waits, then turns to face the actor. Returns the time both are in place.
double approach(Scene& s, double stop) {
  const double dx = s.b.x() - s.a.x(), dz = s.b.z() - s.a.z(), dist = std::hypot(dx, dz);
  if (dist > stop + 0.05) {
    const double f = (dist - stop) / dist;
    s.a.walk_to(s.a.x() + dx * f, s.a.z() + dz * f, heading_towards(s.a.x() + dx * f, s.a.z() + dz * f, s.b.x(), s.b.z()),
                s.gait_a);
  }
  // The reactor turns when the actor is close (or at once when they start close).
  s.b.hold_until(std::max(0.0, s.a.duration() - 0.8));
  face_partner(s, s.b, s.a);
  const double t = std::max(s.a.duration(), s.b.duration());
  s.finish(t);
  return t;
}

// Actor starts `d0` metres from the reactor (drawn) and approaches to `stop`; sets {approach}.
double standard_approach(Scene& s, double stop, double p_walk = 0.7) {
  const bool walks = s.chance(p_walk);
  const double d0 = walks ? s.uniform(1.6, 3.2) : stop + s.uniform(0.0, 0.04);
  const double lateral = s.uniform(-0.3, 0.3) * (walks ? 1.0 : 0.1);
  s.b = Track(s.rig, s.fps, lateral, d0, kPi + s.uniform(-0.35, 0.35) * (walks ? 1.0 : 0.2));
  // No name in the clause: "{a} walks over and hugs {b}" reads better than naming {b} twice.
  s.words["approach"] = walks ? s.pick<std::string>({"walks over and ", "comes closer and ", "steps up and "}) : "";
  s.params["start_distance"] = d0;
  return approach(s, stop);
}

// After the action the actor may turn and walk away (sets {end}); returns the end time.
double maybe_walk_away(Scene& s, double t, double p = 0.3) {
  s.finish(t);
  s.words["end"] = "";
  if (t > 6.0 || !s.chance(p)) return t;  // a turn and a walk take 2-4 s: stay within 10 s
  const double away = heading_towards(s.b.x(), s.b.z(), s.a.x(), s.a.z()) + s.uniform(-0.5, 0.5);
  const double len = s.uniform(1.0, 1.8);
  s.a.walk_to(s.a.x() + std::sin(away) * len, s.a.z() + std::cos(away) * len, away, s.gait_a);
  s.words["end"] = s.pick<std::string>({", then walks away", ", and then walks off", " before walking away"});
  s.params["walks_away"] = true;
  return s.a.duration();
}

// ---------------------------------------------------------------------------------------------
// The actions, in interx_actions() order. Each sets the timing, layers and templates.

void hug(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.40, 0.46));
  const double hold = s.uniform(1.0, 2.5);
  const double t1 = t0 + s.d(0.7), t2 = t1 + hold, t3 = t2 + s.d(0.7);
  s.finish(t3 + 0.3);
  const Envelope e{t0, t1, t2, t3};
  lean(s.a.frames(), s.fps, e, 0.15);
  lean(s.b.frames(), s.fps, e, 0.12);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  const bool pats = s.chance(0.4);
  for (Side side : {Side::kLeft, Side::kRight}) {
    // Hands on the partner's back, arms around the sides: the elbow goes out, not down.
    Reach ra = make_reach(side, e, on(wb, s.fps, joint::kSpine3, sided(other(side), {0.10, 0.02, -0.14})), "open");
    ra.pole = {1.0, 0.1, 0.3};
    if (pats && side == s.side) {
      ra.oscillation_amplitude = 0.04;
      ra.oscillation_axis = direction(wb, s.fps, t1, {0, 0, 1});
      ra.oscillation_hz = 2.5;
    }
    s.reach(s.a, ra);
    Reach rb = make_reach(side, {t0 + 0.15, t1 + 0.15, t2, t3}, on(wa, s.fps, joint::kSpine2, sided(other(side), {0.10, -0.05, -0.13})), "open");
    rb.pole = {1.0, 0.0, 0.3};
    s.reach(s.b, rb);
  }
  s.words["pat"] = pats ? " and pats them on the back" : "";
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} {approach}hugs {b}{pat}{end}.", "{a} and {b} embrace each other in a hug{end}.",
                 "{a} {approach}gives {b} a warm hug{pat}{end}."};
}

void handshake(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.62, 0.72));
  s.side = s.chance(0.15) ? Side::kLeft : Side::kRight;
  const double t1 = t0 + s.d(0.8), t2 = t1 + 0.4 * s.reps + 0.4, t3 = t2 + s.d(0.7);
  s.finish(t3 + 0.3);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  // Both hands go to the point between the two shoulders of that side, at waist height.
  const Target meet = midpoint(on(wa, s.fps, joint::shoulder(s.side)), on(wb, s.fps, joint::shoulder(s.side)), {0, -0.42, 0});
  for (int who = 0; who < 2; ++who) {
    const World& self = who == 0 ? wa : wb;
    Reach r = make_reach(s.side, {t0 + 0.1 * who, t1, t2, t3},
                         [meet, self, fps = s.fps](double t) { return meet(t) + direction(self, fps, t, {0, 0, -0.04}); }, "grasp");
    r.oscillation_amplitude = 0.03;
    r.oscillation_hz = 2.5;
    s.reach(who == 0 ? s.a : s.b, r);
  }
  s.words["hand"] = s.side == Side::kLeft ? " with their left hands" : "";
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} {approach}shakes hands with {b}{hand}{end}.", "{a} and {b} shake hands{hand}{end}.",
                 "{a} {approach}offers a hand and {b} shakes it{hand}{end}."};
}

void wave(Scene& s) {
  const double d0 = s.uniform(2.0, 4.0);
  s.b = Track(s.rig, s.fps, s.uniform(-0.5, 0.5), d0, kPi + s.uniform(-0.2, 0.2));
  face_partner(s, s.b, s.a);
  const double t0 = std::max(s.b.duration(), 0.3) + s.uniform(0.0, 0.5);
  const int waves = s.integer(2, 4);
  const double t1 = t0 + s.d(0.6), t2 = t1 + waves * 0.5, t3 = t2 + s.d(0.6);
  const bool back = s.chance(0.6);
  const double lag = s.uniform(0.4, 0.9);
  s.finish(t3 + (back ? lag : 0) + 0.3);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  auto wave_with = [&](Track& who, const World& self, Side side, double start) {
    Reach r = make_reach(side, {start, start + s.d(0.6), start + s.d(0.6) + waves * 0.5, start + s.d(1.2) + waves * 0.5},
                         on(self, s.fps, joint::shoulder(side), sided(side, {0.22, 0.42, 0.12})), "wave");
    r.oscillation_amplitude = 0.09;
    r.oscillation_axis = direction(self, s.fps, start, {1, 0, 0});
    r.oscillation_hz = 2.0;
    s.reach(who, r);
  };
  wave_with(s.a, wa, s.side, t0);
  if (back) wave_with(s.b, wb, s.chance(0.8) ? Side::kRight : Side::kLeft, t0 + lag);
  s.words["hand"] = side_word(s.side);
  s.words["back"] = back ? " and {b} waves back" : "";
  s.templates = {"{a} waves at {b} with the {hand} hand{back}.", "{a} raises the {hand} hand and waves to {b} from a distance{back}.",
                 "standing a few steps apart, {a} waves hello to {b}{back}."};
}

void grab(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.6, 0.7));
  const double t1 = t0 + s.d(0.5), t2 = t1 + s.uniform(0.8, 1.6), t3 = t2 + s.d(0.6);
  s.finish(t3 + 0.4);
  // The reactor's arm on the actor's side of the grab is pulled towards the actor.
  const Side theirs = other(s.side);
  lean(s.b.frames(), s.fps, {t1, t1 + 0.3, t2, t3}, 0.12, 0.0, 0.15 * side_sign(theirs));
  const World wa = s.snap(s.a);
  Reach rb = make_reach(theirs, {t1, t1 + 0.3, t2, t3}, midpoint(on(wa, s.fps, joint::kSpine1), on(s.snap(s.b), s.fps, joint::shoulder(theirs), {0, -0.35, 0.1})), "relaxed");
  s.reach(s.b, rb);
  const World wb = s.snap(s.b);
  s.reach(s.a, make_reach(s.side, {t0, t1, t2, t3}, on(wb, s.fps, joint::wrist(theirs), {0, 0.03, 0.06}), "grasp"));
  s.words["hand"] = side_word(s.side);
  s.words["their"] = side_word(theirs);
  maybe_walk_away(s, t3 + 0.4);
  s.templates = {"{a} {approach}grabs {b} by the {their} arm{end}.", "{a} grabs the arm of {b} with the {hand} hand and tugs it{end}.",
                 "{a} {approach}seizes {b}'s wrist with the {hand} hand{end}."};
}

void hit(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.62, 0.72));
  const double punch = s.d(0.22), back = s.d(0.35);
  std::vector<double> hits;
  for (int k = 0; k < s.reps; ++k) hits.push_back(t0 + 0.2 + k * (punch + back + 0.15));
  const double t_end = hits.back() + punch + back;
  s.b.hold_until(hits.back() + punch);
  const bool steps_back = s.chance(0.6);
  if (steps_back) {
    const double away = heading_towards(s.a.x(), s.a.z(), s.b.x(), s.b.z());
    GaitOptions g = s.gait_b;
    g.backwards = true;
    s.b.walk_to(s.b.x() + std::sin(away) * 0.35, s.b.z() + std::cos(away) * 0.35, s.b.yaw(), g);
  }
  s.finish(t_end + 0.4);
  for (double h : hits) lean(s.b.frames(), s.fps, {h + punch * 0.7, h + punch + 0.1, h + punch + 0.1, h + punch + 0.6}, -0.25, 0, 0.2);
  const World wb = s.snap(s.b);
  const Target chest = on(wb, s.fps, joint::kSpine3, {s.uniform(-0.08, 0.08), s.uniform(-0.05, 0.12), 0.12});
  for (double h : hits) {
    Reach r = make_reach(s.side, {h, h + punch, h + punch + 0.05, h + punch + back}, chest, "fist");
    r.shape_moving = hand_shape("fist");
    s.reach(s.a, r);
  }
  lean(s.a.frames(), s.fps, {t0, t0 + 0.2, t_end - 0.2, t_end}, 0.1, 0, 0.25 * side_sign(s.side) * -1);
  s.words["hand"] = side_word(s.side);
  s.words["times"] = times_word(s.reps);
  s.words["back"] = steps_back ? " and {b} staggers back" : "";
  maybe_walk_away(s, t_end + 0.4);
  s.templates = {"{a} {approach}punches {b} in the chest {times}{back}{end}.", "{a} hits {b} {times} with the {hand} fist{back}{end}.",
                 "{a} {approach}strikes {b} with a {hand}-handed punch{back}{end}."};
}

void kick(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.85, 0.95));
  const double up = s.d(0.5), down = s.d(0.55);
  const double t1 = t0 + 0.3 + up, t3 = t1 + 0.1 + down;
  s.b.hold_until(t1);
  const double away = heading_towards(s.a.x(), s.a.z(), s.b.x(), s.b.z());
  GaitOptions g = s.gait_b;
  g.backwards = true;
  s.b.walk_to(s.b.x() + std::sin(away) * 0.3, s.b.z() + std::cos(away) * 0.3, s.b.yaw(), g);
  s.finish(t3 + 0.4);
  lean(s.b.frames(), s.fps, {t1 - 0.05, t1 + 0.15, t1 + 0.3, t1 + 0.9}, 0.3);
  const World wb = s.snap(s.b);
  const Side theirs = other(s.side);
  const bool high = s.chance(0.4);
  const Target aim = on(wb, s.fps, high ? joint::hip(theirs) : joint::knee(theirs), {0, high ? -0.05 : 0.1, 0.1});
  lean(s.a.frames(), s.fps, {t0 + 0.2, t1, t1 + 0.1, t3}, -0.25);
  leg_reach(s.rig, s.a.frames(), s.fps, {t0 + 0.3, t1, t1 + 0.1, t3}, s.side, aim);
  s.words["leg"] = side_word(s.side);
  s.words["where"] = high ? "in the hip" : "in the leg";
  maybe_walk_away(s, t3 + 0.4);
  s.templates = {"{a} {approach}kicks {b} {where} with the {leg} foot{end}.", "{a} kicks {b} and {b} doubles over and steps back{end}.",
                 "{a} {approach}lifts the {leg} leg and kicks {b} {where}{end}."};
}

void posing(Scene& s) {
  // Side by side facing the camera (+Z), the reactor on the actor's `side`.
  const double gap = s.uniform(0.42, 0.5);
  s.b = Track(s.rig, s.fps, side_sign(s.side) * s.uniform(1.0, 1.6), s.uniform(0.3, 0.9), -side_sign(s.side) * kPi / 2);
  s.b.walk_to(side_sign(s.side) * gap, 0.0, 0.0, s.gait_b);
  s.a.hold_until(std::max(0.0, s.b.duration() - 1.0));
  const double t0 = s.b.duration();
  const std::string sign_a = s.pick<std::string>({"scissors", "thumb_up", "wave"}), sign_b = s.pick<std::string>({"scissors", "thumb_up"});
  const double t1 = t0 + s.d(0.7), t2 = t1 + s.uniform(1.5, 2.5), t3 = t2 + s.d(0.7);
  s.finish(t3 + 0.3);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  const Side inner = s.side, outer = other(s.side);
  Reach around = make_reach(inner, {t0, t1, t2, t3}, on(wb, s.fps, joint::shoulder(inner), {0, 0.05, -0.05}), "relaxed");
  around.pole = {0.6, 0.3, -0.2};
  s.reach(s.a, around);
  s.reach(s.a, make_reach(outer, {t0 + 0.2, t1, t2, t3}, on(wa, s.fps, joint::shoulder(outer), sided(outer, {0.1, 0.25, 0.25})), sign_a));
  s.reach(s.b, make_reach(outer, {t0 + 0.1, t1, t2, t3}, on(wa, s.fps, joint::kSpine1, sided(outer, {0.1, 0.05, -0.1})), "relaxed"));
  s.reach(s.b, make_reach(inner, {t0 + 0.3, t1, t2, t3}, on(wb, s.fps, joint::shoulder(inner), sided(inner, {0.1, 0.25, 0.25})), sign_b));
  auto sign_words = [](const std::string& n) { return n == "scissors" ? "a peace sign" : n == "thumb_up" ? "a thumbs up" : "an open hand"; };
  s.words["sa"] = sign_words(sign_a);
  s.words["sb"] = sign_words(sign_b);
  s.templates = {"{b} steps next to {a} and they pose together for a photo.",
                 "{a} puts an arm around {b}'s shoulders and shows {sa} while {b} shows {sb}.",
                 "{a} and {b} stand side by side and pose, {a} making {sa} and {b} making {sb}."};
}

// Pushing with both hands; `hard` knocks the partner over (knock over).
void push_with(Scene& s, bool hard) {
  const double t0 = standard_approach(s, s.uniform(0.55, 0.62));
  const double t1 = t0 + s.d(0.45);
  const double distance = hard ? s.uniform(0.35, 0.5) : s.uniform(0.5, 0.9);
  s.b.hold_until(t1 - 0.05);
  const double away = heading_towards(s.a.x(), s.a.z(), s.b.x(), s.b.z());
  GaitOptions g = s.gait_b;
  g.backwards = true;
  g.speed = 1.3;
  s.b.walk_to(s.b.x() + std::sin(away) * distance, s.b.z() + std::cos(away) * distance, s.b.yaw(), g);
  const double t_back = s.b.duration();
  s.finish(t_back + (hard ? 1.8 : 0.5));
  lean(s.b.frames(), s.fps, {t1 - 0.1, t1 + 0.15, t_back - 0.2, t_back + 0.4}, -0.25);
  if (hard) {
    sit_on_floor(s.rig, s.b.frames(), s.fps, {t_back, t_back + 0.9, 1e9, 1e9});
    const World wb0 = s.snap(s.b);
    for (Side side : {Side::kLeft, Side::kRight}) {  // hands go back to break the fall
      s.reach(s.b, make_reach(side, {t_back, t_back + 0.7, 1e9, 1e9}, on(wb0, s.fps, joint::kPelvis, sided(side, {0.25, -0.05, -0.25})), "open"));
    }
  }
  const World wb = s.snap(s.b);
  lean(s.a.frames(), s.fps, {t0, t1, t1 + 0.2, t1 + 0.7}, 0.2);
  for (Side side : {Side::kLeft, Side::kRight}) {
    s.reach(s.a, make_reach(side, {t0, t1, t1 + 0.15, t1 + 0.7}, on(wb, s.fps, joint::kSpine3, sided(other(side), {0.12, 0.0, 0.13})), "open"));
  }
}

void push(Scene& s) {
  push_with(s, false);
  maybe_walk_away(s, s.a.duration());
  s.templates = {"{a} {approach}pushes {b} away with both hands{end}.", "{a} shoves {b} in the chest and {b} stumbles backwards{end}.",
                 "{a} {approach}pushes {b}, who takes a few steps back{end}."};
}

void pull(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.65, 0.75));
  const Side theirs = other(s.side);
  const double t1 = t0 + s.d(0.6), distance = s.uniform(0.7, 1.3);
  const double toward = heading_towards(s.b.x(), s.b.z(), s.a.x(), s.a.z());
  GaitOptions back = s.gait_a;
  back.backwards = true;
  back.speed = 0.8;
  s.finish(t1 + 0.2);
  s.a.walk_to(s.a.x() + std::sin(toward) * distance, s.a.z() + std::cos(toward) * distance, s.a.yaw(), back);
  s.b.hold_until(t1 + 0.4);
  GaitOptions fwd = s.gait_b;
  fwd.speed = 0.8;
  s.b.walk_to(s.b.x() + std::sin(toward) * distance, s.b.z() + std::cos(toward) * distance, s.b.yaw(), fwd);
  const double t2 = std::max(s.a.duration(), s.b.duration());
  s.finish(t2 + 0.5);
  lean(s.a.frames(), s.fps, {t1, t1 + 0.3, t2 - 0.3, t2}, -0.2);
  lean(s.b.frames(), s.fps, {t1, t1 + 0.3, t2 - 0.3, t2 + 0.3}, 0.2);
  const World wa = s.snap(s.a), wb0 = s.snap(s.b);
  // The reactor's arm is drawn out towards the actor; the actor's hand holds its wrist.
  s.reach(s.b, make_reach(theirs, {t0 + 0.2, t1, t2, t2 + 0.5}, midpoint(on(wa, s.fps, joint::kSpine1), on(wb0, s.fps, joint::kSpine1), {0, 0.05, 0}), "relaxed"));
  const World wb = s.snap(s.b);
  s.reach(s.a, make_reach(s.side, {t0, t1, t2, t2 + 0.5}, on(wb, s.fps, joint::wrist(theirs)), "grasp"));
  s.words["hand"] = side_word(s.side);
  s.templates = {"{a} {approach}grabs {b} by the hand and pulls them forward.", "{a} takes {b}'s hand and walks backwards, pulling {b} along.",
                 "{a} pulls {b} towards them with the {hand} hand."};
}

void sit_on_leg(Scene& s) {
  // The reactor half squats; the actor stands in front of the reactor's knee, facing the same
  // way, and sits down on the thigh.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, 0.0);
  const Side knee = s.side;
  s.a = Track(s.rig, s.fps, side_sign(knee) * s.uniform(0.05, 0.12) + s.uniform(-0.4, 0.4), s.uniform(1.0, 2.0), kPi);
  const double stand_x = side_sign(knee) * 0.1, stand_z = 0.62;
  s.a.walk_to(stand_x, stand_z, 0.0, s.gait_a);
  const double t0 = s.a.duration();
  const double t1 = t0 + s.d(1.0), t2 = t1 + s.uniform(1.0, 2.5), t3 = t2 + s.d(1.0);
  s.finish(t3 + 0.4);
  shift_pelvis(s.rig, s.b.frames(), s.fps, {std::max(0.0, t0 - 1.2), t0 - 0.2, t3 - 0.2, t3 + 0.3}, [](double) { return Vec3{0, -0.33, -0.12}; }, 0.3);
  lean(s.b.frames(), s.fps, {std::max(0.0, t0 - 1.2), t0 - 0.2, t3 - 0.2, t3 + 0.3}, 0.1);
  const World wb = s.snap(s.b);
  shift_pelvis_towards(s.rig, s.a.frames(), s.fps, {t0, t1, t2, t3}, on(wb, s.fps, joint::knee(knee), {0, 0.13, -0.12}), 0.2);
  lean(s.a.frames(), s.fps, {t0, t1, t2, t3}, 0.2);
  const World wa = s.snap(s.a);
  for (Side side : {Side::kLeft, Side::kRight}) {
    s.reach(s.b, make_reach(side, {t0, t1, t2, t3}, on(wa, s.fps, joint::kSpine1, sided(side, {0.14, 0.0, 0.02})), "open"));
  }
  s.words["leg"] = side_word(knee);
  s.templates = {"{b} crouches and {a} sits down on {b}'s {leg} leg.", "{a} sits on the lap of {b}, who holds them by the waist.",
                 "{a} walks over and sits on {b}'s {leg} thigh, then stands up again."};
}

void slap(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.6, 0.68));
  const Side theirs = other(s.side);
  const double hit = t0 + 0.25 + s.d(0.45) + 0.22;
  s.finish(hit + 1.4);
  // The head snaps away from the slap.
  const World wb0 = s.snap(s.b);
  look_at(s.rig, s.b.frames(), s.fps, {hit - 0.05, hit + 0.12, hit + 0.5, hit + 1.2},
          on(wb0, s.fps, joint::kHead, sided(s.side, {0.8, -0.1, 0.6})));
  const World wb = s.snap(s.b);
  // Wind up beside the own head, then the swing: a short fast path, not one from the hip.
  const World wa = s.snap(s.a);
  Reach r = keyed_reach(s.side, {{hit - 0.22, on(wa, s.fps, joint::shoulder(s.side), sided(s.side, {0.25, 0.2, 0.05})), "open"},
                                 {hit, on(wb, s.fps, joint::kHead, sided(theirs, {0.09, -0.04, 0.05})), "open"},
                                 {hit + 0.05, on(wb, s.fps, joint::kHead, sided(theirs, {0.09, -0.04, 0.05})), "open"}},
                        s.d(0.45), s.d(0.5));
  r.shape_moving = hand_shape("open");
  r.pole = {0.9, 0.0, -0.2};
  s.reach(s.a, r);
  s.words["hand"] = side_word(s.side);
  maybe_walk_away(s, hit + 1.4);
  s.templates = {"{a} {approach}slaps {b} across the face{end}.", "{a} slaps {b} on the cheek with the {hand} hand{end}.",
                 "{a} {approach}gives {b} a slap and {b}'s head turns away{end}."};
}

void pat_on_back(Scene& s) {
  // The actor comes alongside the reactor (who faces +Z) on the reactor's left or right.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, s.uniform(-0.2, 0.2));
  const Side where = s.chance(0.5) ? Side::kLeft : Side::kRight;  // side of the reactor
  s.a = Track(s.rig, s.fps, side_sign(where) * s.uniform(1.2, 2.0), s.uniform(-1.5, 0.5), 0.0);
  s.a.walk_to(side_sign(where) * 0.42, -0.05, s.b.yaw(), s.gait_a);
  s.side = other(where);  // the actor's inner hand
  const double t0 = s.a.duration();
  const int pats = s.integer(2, 4);
  const double t1 = t0 + s.d(0.6), t2 = t1 + pats * 0.4, t3 = t2 + s.d(0.5);
  s.finish(t3 + 0.3);
  const World wa = s.snap(s.a);
  look_at(s.rig, s.b.frames(), s.fps, {t0 - 0.3, t0 + 0.2, t3, t3 + 0.4}, on(wa, s.fps, joint::kHead));
  const World wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0, t1, t2, t3}, on(wb, s.fps, joint::kSpine3, {0, 0.02, -0.13}), "open");
  r.oscillation_amplitude = 0.04;
  r.oscillation_axis = direction(wb, s.fps, t1, {0, 0, 1});
  r.oscillation_hz = 2.5;
  r.pole = {0.6, -0.4, -0.4};
  s.reach(s.a, r);
  s.words["times"] = times_word(pats);
  s.words["hand"] = side_word(s.side);
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} walks up beside {b} and pats them on the back{end}.", "{a} pats {b} on the back {times} with the {hand} hand{end}.",
                 "{a} gives {b} a friendly pat on the back{end}."};
}

void point_finger(Scene& s) {
  const double d0 = s.uniform(1.2, 2.8);
  s.b = Track(s.rig, s.fps, s.uniform(-0.4, 0.4), d0, kPi + s.uniform(-0.3, 0.3));
  face_partner(s, s.b, s.a);
  const double t0 = s.uniform(0.2, 0.6);
  const double t1 = t0 + s.d(0.6), t2 = t1 + s.uniform(1.0, 2.0), t3 = t2 + s.d(0.6);
  const bool self = s.chance(0.5);
  s.finish(t3 + 0.5);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  const Target b_chest = on(wb, s.fps, joint::kSpine3);
  const Target a_shoulder = on(wa, s.fps, joint::shoulder(s.side));
  s.reach(s.a, make_reach(s.side, {t0, t1, t2, t3}, [b_chest, a_shoulder](double t) {
            const Vec3 sh = a_shoulder(t);
            return sh + (b_chest(t) + Vec3{0, 0.15, 0} - sh).normalized() * 0.75;  // the arm points, outstretched
          }, "point"));
  if (self) s.reach(s.b, make_reach(Side::kRight, {t1, t1 + 0.5, t2, t3 + 0.3}, on(wb, s.fps, joint::kSpine3, {0.03, 0.02, 0.16}), "point"));
  s.words["hand"] = side_word(s.side);
  s.words["self"] = self ? " and {b} points at themselves as if asking who, me?" : "";
  s.templates = {"{a} points a finger at {b}{self}.", "{a} raises the {hand} arm and points at {b}{self}.",
                 "from a few steps away {a} points at {b} with the {hand} index finger."};
}

void walk_towards(Scene& s) {
  const double d0 = s.uniform(3.0, 4.5);
  s.b = Track(s.rig, s.fps, s.uniform(-0.5, 0.5), d0, kPi + s.uniform(-0.2, 0.2));
  const bool both = s.chance(0.4);
  s.gait_a.speed *= s.tempo;
  const double stop = s.uniform(0.8, 1.1);
  if (both) {
    // They meet half way.
    const double mx = s.b.x() / 2, mz = s.b.z() / 2, dx = s.b.x(), dz = s.b.z(), dist = std::hypot(dx, dz);
    const double h = stop / 2 / dist;
    s.a.walk_to(mx - dx * h, mz - dz * h, heading_towards(0, 0, dx, dz), s.gait_a);
    s.b.hold(s.uniform(0.0, 0.6));
    s.b.walk_to(mx + dx * h, mz + dz * h, heading_towards(dx, dz, 0, 0), s.gait_b);
  } else {
    approach(s, stop);
  }
  s.finish(std::max(s.a.duration(), s.b.duration()) + s.uniform(0.3, 0.8));
  s.words["speed"] = s.tempo < 0.9 ? " slowly" : s.tempo > 1.15 ? " quickly" : "";
  if (both) {
    s.templates = {"{a} and {b} walk towards each other and stop face to face.", "the two people walk{speed} towards each other and meet in the middle.",
                   "{a} and {b} approach each other from a few metres apart."};
  } else {
    s.templates = {"{a} walks{speed} towards {b} and stops in front of them.", "{a} approaches {b}, who stands waiting.",
                   "{b} stands still while {a} walks{speed} over to them."};
  }
}

void knock_over(Scene& s) {
  push_with(s, true);
  s.templates = {"{a} {approach}knocks {b} over and {b} falls to the ground.", "{a} shoves {b} hard and {b} falls down sitting on the floor.",
                 "{a} {approach}pushes {b} so hard that they fall over."};
}

void step_on_foot(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.5, 0.56));
  const Side theirs = other(s.side);
  const double t1 = t0 + 0.2 + s.d(0.5), t2 = t1 + s.uniform(0.4, 0.9), t3 = t2 + s.d(0.5);
  s.finish(t3 + 1.2);
  const World wb0 = s.snap(s.b);
  // The foot lands on the partner's foot; the pelvis shifts forward over it.
  const Target b_toes = on(wb0, s.fps, joint::foot(theirs), {0, 0, -0.05}), b_ankle = on(wb0, s.fps, joint::ankle(theirs));
  const Target on_foot = [b_toes, b_ankle](double t) { return Vec3{b_toes(t).x, b_ankle(t).y + 0.06, b_toes(t).z}; };
  shift_pelvis(s.rig, s.a.frames(), s.fps, {t0 + 0.1, t1, t2, t3}, [](double) { return Vec3{0, -0.05, 0.1}; });
  leg_reach(s.rig, s.a.frames(), s.fps, {t0 + 0.2, t1, t2, t3}, s.side, on_foot);
  // The partner pulls the foot up in pain after it is released, leaning forward.
  const bool hops = s.chance(0.6);
  if (hops) {
    lean(s.b.frames(), s.fps, {t2, t3, t3 + 0.3, t3 + 1.0}, 0.3);
    const Target raised = on(wb0, s.fps, joint::ankle(theirs), {0, 0.2, 0.05});
    leg_reach(s.rig, s.b.frames(), s.fps, {t2 + 0.1, t3 + 0.1, t3 + 0.4, t3 + 1.0}, theirs, raised);
  }
  s.words["leg"] = side_word(s.side);
  s.words["pain"] = hops ? " and {b} lifts the foot in pain" : "";
  s.templates = {"{a} {approach}steps on {b}'s foot{pain}.", "{a} stamps on the foot of {b} with the {leg} foot{pain}.",
                 "{a} {approach}treads on {b}'s toes{pain}."};
}

void high_five(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.7, 0.85));
  const bool both = s.chance(0.25);
  const double t1 = t0 + s.d(0.5), t2 = t1 + 0.1, t3 = t2 + s.d(0.6);
  s.finish(t3 + 0.4);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  std::vector<Side> sides = both ? std::vector<Side>{Side::kLeft, Side::kRight} : std::vector<Side>{s.side};
  for (Side side : sides) {
    // Palms meet above the shoulders, between the actor's hand and the reactor's opposite one.
    const Target meet = midpoint(on(wa, s.fps, joint::shoulder(side)), on(wb, s.fps, joint::shoulder(other(side))), {0, 0.3, 0});
    for (int who = 0; who < 2; ++who) {
      const World& self = who == 0 ? wa : wb;
      Reach r = make_reach(who == 0 ? side : other(side), {t0, t1, t2, t3},
                           [meet, self, fps = s.fps](double t) { return meet(t) + direction(self, fps, t, {0, 0, -0.04}); }, "open");
      r.shape_moving = hand_shape("open");
      r.pole = {0.7, -0.2, -0.2};
      s.reach(who == 0 ? s.a : s.b, r);
    }
  }
  s.words["hand"] = side_word(s.side);
  s.words["kind"] = both ? "a double high five with both hands" : "a high five";
  maybe_walk_away(s, t3 + 0.4);
  s.templates = {"{a} {approach}gives {b} {kind}{end}.", "{a} and {b} slap their raised hands together in {kind}{end}.",
                 "{a} raises a hand and {b} meets it for {kind}{end}."};
}

void chase(Scene& s) {
  const double lead = s.uniform(1.5, 2.5), run = s.uniform(4.0, 6.0), heading = s.uniform(-0.4, 0.4);
  s.b = Track(s.rig, s.fps, std::sin(heading) * lead, std::cos(heading) * lead, heading);
  GaitOptions flee = s.gait_b, chase = s.gait_a;
  flee.speed = s.uniform(1.8, 2.2);
  flee.step_length = 0.9;
  chase.speed = flee.speed * s.uniform(1.05, 1.2);
  chase.step_length = 0.95;
  const double reach = lead + run - 0.7;
  s.a.hold(s.uniform(0.0, 0.3));
  s.b.walk_to(std::sin(heading) * (lead + run), std::cos(heading) * (lead + run), heading, flee);
  s.a.walk_to(std::sin(heading) * reach, std::cos(heading) * reach, heading, chase);
  const double t = std::max(s.a.duration(), s.b.duration());
  const bool tags = s.chance(0.5);
  s.finish(t + 0.8);
  if (tags) {
    const World wb = s.snap(s.b);
    s.reach(s.a, make_reach(s.side, {t - 0.3, t + 0.1, t + 0.3, t + 0.8}, on(wb, s.fps, joint::kSpine3, {0, 0, -0.14}), "open"));
  }
  s.words["tag"] = tags ? " and catches them" : "";
  s.templates = {"{a} chases {b}{tag}.", "{b} runs away and {a} runs after them{tag}.", "{a} runs after {b}, who is fleeing{tag}."};
}

void whisper(Scene& s) {
  // The actor steps to the reactor's side and leans to their ear.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, s.uniform(-0.2, 0.2));
  const Side ear = s.chance(0.5) ? Side::kLeft : Side::kRight;
  s.a = Track(s.rig, s.fps, side_sign(ear) * s.uniform(0.8, 1.6), s.uniform(0.5, 1.5), kPi);
  s.a.walk_to(side_sign(ear) * 0.36, 0.08, s.b.yaw() - side_sign(ear) * kPi / 2, s.gait_a);
  const double t0 = s.a.duration();
  const double t1 = t0 + s.d(0.8), t2 = t1 + s.uniform(1.2, 2.2), t3 = t2 + s.d(0.8);
  s.finish(t3 + 0.4);
  const World wb0 = s.snap(s.b);
  lean(s.a.frames(), s.fps, {t0, t1, t2, t3}, 0.25, 0, 0);
  look_at(s.rig, s.a.frames(), s.fps, {t0, t1, t2, t3}, on(wb0, s.fps, joint::kHead, sided(ear, {0.1, 0, 0})));
  const World wa = s.snap(s.a);
  // A hand cupped beside the mouth, on the side away from the partner's face.
  s.side = s.chance(0.5) ? Side::kRight : Side::kLeft;
  s.reach(s.a, make_reach(s.side, {t0 + 0.2, t1, t2, t3}, on(wa, s.fps, joint::kHead, sided(s.side, {0.08, -0.08, 0.17})), "grasp"));
  lean(s.b.frames(), s.fps, {t0 + 0.2, t1, t2, t3}, 0, side_sign(ear) * 0.12);
  s.words["ear"] = side_word(ear);
  s.templates = {"{a} leans over and whispers in {b}'s ear.", "{a} walks up beside {b} and whispers something into the {ear} ear.",
                 "{a} cups a hand and whispers a secret to {b}."};
}

void support(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.55, 0.65), 0.5);
  const double t1 = t0 + s.d(0.6), t2 = t1 + s.uniform(1.0, 2.0), t3 = t2 + s.d(0.8);
  s.finish(t3 + 0.4);
  // The reactor stumbles forward and sags; the actor catches them under the shoulders.
  shift_pelvis(s.rig, s.b.frames(), s.fps, {t0 - 0.3, t1, t2, t3}, [](double) { return Vec3{0, -0.12, 0.0}; });
  lean(s.b.frames(), s.fps, {t0 - 0.3, t1, t2, t3}, 0.45, s.uniform(-0.15, 0.15));
  const World wb = s.snap(s.b);
  lean(s.a.frames(), s.fps, {t0, t1, t2, t3}, 0.2);
  for (Side side : {Side::kLeft, Side::kRight}) {
    Reach r = make_reach(side, {t0 - 0.2, t1 - 0.1, t2, t3}, on(wb, s.fps, joint::shoulder(other(side)), {0, -0.12, 0.02}), "grasp");
    r.pole = {0.7, -0.4, -0.1};
    s.reach(s.a, r);
  }
  s.templates = {"{b} stumbles and {a} supports them with both hands.", "{a} catches {b} by the shoulders and holds them up.",
                 "{b} loses balance and {a} steadies them with their hands."};
}

void rock_paper_scissors(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.8, 1.0), 0.4);
  const std::vector<std::string> names = {"rock", "paper", "scissors"};
  const int ga = s.integer(0, 2), gb = s.integer(0, 2);
  const int pumps = 3;
  const double t1 = t0 + s.d(0.5), t_show = t1 + pumps * 0.5, t2 = t_show + s.uniform(0.8, 1.4), t3 = t2 + s.d(0.5);
  s.finish(t3 + 0.3);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  for (int who = 0; who < 2; ++who) {
    const World& self = who == 0 ? wa : wb;
    const Side hand = who == 0 ? s.side : Side::kRight;
    const Target fist = on(self, s.fps, joint::shoulder(hand), sided(hand, {-0.08, -0.22, 0.32}));
    // Three pumps of the fist (two per second), then the hand opens into its sign.
    const Target pumping = [fist, t1](double t) { return fist(t) + Vec3{0, 0.07 * std::sin(2 * kPi * 2.0 * (t - t1)), 0}; };
    const std::string& sign = names[static_cast<size_t>(who == 0 ? ga : gb)];
    s.reach(who == 0 ? s.a : s.b,
            keyed_reach(hand, {{t1, pumping, "fist"}, {t_show - 0.01, pumping, "fist"}, {t_show + 0.15, fist, sign == "rock" ? "fist" : sign},
                               {t2, fist, sign == "rock" ? "fist" : sign}},
                        t1 - t0 - 0.05 * who, t3 - t2));
  }
  s.words["ga"] = names[static_cast<size_t>(ga)];
  s.words["gb"] = names[static_cast<size_t>(gb)];
  const int outcome = (ga - gb + 3) % 3;  // 1: a wins
  s.words["result"] = outcome == 0 ? "it is a tie, both showing {ga}" : outcome == 1 ? "{a} wins with {ga}" : "{b} wins with {gb}";
  s.params["gestures"] = {names[static_cast<size_t>(ga)], names[static_cast<size_t>(gb)]};
  s.templates = {"{a} and {b} play rock paper scissors; {a} shows {ga} and {b} shows {gb}.",
                 "two people play rock paper scissors and {result}.", "{a} plays {ga} against {b}'s {gb} in rock paper scissors."};
}

void dance(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.6, 0.7), 0.4);
  const double hz = s.uniform(0.6, 0.9) * s.tempo;
  const int beats = std::min(s.integer(3, 6), std::max(2, static_cast<int>((8.5 - t0) * hz)));
  const double t1 = t0 + 0.6, t2 = t1 + beats / hz, t3 = t2 + 0.6;
  s.finish(t3 + 0.3);
  const double amp = s.uniform(0.05, 0.09);
  const Envelope e{t0, t1, t2, t3};
  // Both sway the same way in the world: for people face to face that is opposite body sides.
  for (int who = 0; who < 2; ++who) {
    const double sign = who == 0 ? 1.0 : -1.0;
    shift_pelvis(s.rig, (who == 0 ? s.a : s.b).frames(), s.fps, e, [=](double t) {
      const double ph = 2 * kPi * hz * (t - t0);
      return Vec3{sign * amp * std::sin(ph), -0.03 + 0.025 * std::cos(2 * ph), 0};
    });
  }
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  for (Side side : {Side::kLeft, Side::kRight}) {
    const Target meet = midpoint(on(wa, s.fps, joint::shoulder(side)), on(wb, s.fps, joint::shoulder(other(side))), {0, -0.3, 0});
    s.reach(s.a, make_reach(side, e, meet, "grasp"));
    s.reach(s.b, make_reach(other(side), e, offset_by(meet, {0, 0.02, 0}), "grasp"));
  }
  s.words["speed"] = hz < 0.7 ? "slowly " : hz > 0.9 ? "quickly " : "";
  s.templates = {"{a} and {b} hold hands and dance, swaying {speed}from side to side.", "two people dance together holding both hands.",
                 "{a} takes {b}'s hands and they sway {speed}to the music."};
}

// Side by side facing +Z with the reactor on the actor's `side`, after walking into place.
double side_by_side(Scene& s, double gap) {
  s.b = Track(s.rig, s.fps, side_sign(s.side) * s.uniform(0.9, 1.5), s.uniform(-0.6, 0.6), -side_sign(s.side) * kPi / 2);
  s.b.walk_to(side_sign(s.side) * gap, 0.0, 0.0, s.gait_b);
  s.a.hold_until(std::max(0.0, s.b.duration() - 0.5));
  const double t = s.b.duration();
  s.finish(t);
  return t;
}

void link_arms(Scene& s) {
  const double t0 = side_by_side(s, s.uniform(0.38, 0.44));
  const double t1 = t0 + s.d(0.8), distance = s.uniform(1.5, 2.5);
  s.finish(t1);
  GaitOptions g = s.gait_a;
  g.speed = 0.9;
  s.a.walk_to(s.a.x(), s.a.z() + distance, 0.0, g);
  s.b.walk_to(s.b.x(), s.b.z() + distance, 0.0, g);
  const double t2 = std::max(s.a.duration(), s.b.duration());
  s.finish(t2 + 0.8);
  const Side inner = s.side;
  // The reactor's inner hand rests on their belly so the elbow sticks out; the actor hooks in.
  const World wb0 = s.snap(s.b);
  s.reach(s.b, make_reach(other(inner), {t0, t1, t2, t2 + 0.8}, on(wb0, s.fps, joint::kSpine1, sided(other(inner), {0.02, 0.05, 0.16})), "relaxed"));
  const World wb = s.snap(s.b);
  Reach hook = make_reach(inner, {t0, t1, t2, t2 + 0.8}, on(wb, s.fps, joint::elbow(other(inner)), {0, -0.02, 0.1}), "grasp");
  hook.pole = {0.6, -0.5, -0.3};
  s.reach(s.a, hook);
  s.templates = {"{a} and {b} link arms and walk forward together.", "{a} hooks an arm through {b}'s arm and they stroll off side by side.",
                 "the two people walk arm in arm."};
}

void shoulder_to_shoulder(Scene& s) {
  const double t0 = side_by_side(s, s.uniform(0.36, 0.4));
  const double t1 = t0 + s.d(0.8), t2 = t1 + s.uniform(1.5, 3.0), t3 = t2 + s.d(0.8);
  s.finish(t3 + 0.3);
  const Envelope e{t0, t1, t2, t3};
  lean(s.a.frames(), s.fps, e, 0, side_sign(s.side) * 0.1);
  lean(s.b.frames(), s.fps, e, 0, -side_sign(s.side) * 0.1);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  Reach ra = make_reach(s.side, e, on(wb, s.fps, joint::shoulder(s.side), {0, 0.04, -0.03}), "relaxed");
  ra.pole = {0.6, 0.3, -0.3};
  s.reach(s.a, ra);
  Reach rb = make_reach(other(s.side), e, on(wa, s.fps, joint::shoulder(other(s.side)), {0, 0.0, -0.06}), "relaxed");
  rb.pole = {0.6, 0.2, -0.3};
  s.reach(s.b, rb);
  s.templates = {"{a} and {b} stand shoulder to shoulder with their arms around each other.",
                 "{b} walks up beside {a} and they lean their shoulders together.",
                 "two people stand side by side, shoulders touching, arms over each other's shoulders."};
}

void bend(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(1.1, 1.5), 0.4);
  const double depth = s.uniform(0.5, 0.9);
  const double t1 = t0 + s.d(0.8), t2 = t1 + s.uniform(0.4, 1.0), t3 = t2 + s.d(0.8);
  const bool back = s.chance(0.6);
  const double lag = s.uniform(0.3, 0.7);
  s.finish(t3 + (back ? lag : 0) + 0.3);
  for (int who = 0; who < (back ? 2 : 1); ++who) {
    Track& t = who == 0 ? s.a : s.b;
    const double o = who * lag, deep = who == 0 ? depth : depth * 0.8;
    lean(t.frames(), s.fps, {t0 + o, t1 + o, t2 + o, t3 + o}, deep);
    shift_pelvis(s.rig, t.frames(), s.fps, {t0 + o, t1 + o, t2 + o, t3 + o}, [deep](double) { return Vec3{0, -0.02, -0.12 * deep}; });
    const World w = s.snap(t);
    for (Side side : {Side::kLeft, Side::kRight}) {
      s.reach(t, make_reach(side, {t0 + o, t1 + o, t2 + o, t3 + o}, on(w, s.fps, joint::knee(side), {0, 0.18, 0.06}), "open"));
    }
  }
  s.words["deep"] = depth > 0.75 ? "deeply " : "";
  s.words["back"] = back ? " and {b} bows back" : "";
  s.templates = {"{a} bows {deep}to {b}{back}.", "{a} bends forward at the waist in front of {b}{back}.",
                 "facing {b}, {a} bends over in a {deep}bow{back}."};
}

void carry_on_back(Scene& s) {
  // The reactor stands with their back to the actor, crouches, the actor climbs on, and the
  // reactor carries them forward.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, 0.0);
  s.a = Track(s.rig, s.fps, s.uniform(-0.4, 0.4), -s.uniform(1.0, 2.0), 0.0);
  s.a.walk_to(0.0, -0.42, 0.0, s.gait_a);
  const double t0 = s.a.duration();
  const double t_on = t0 + s.d(1.0), distance = s.uniform(1.0, 2.0);
  s.finish(t_on + 0.4);
  GaitOptions g = s.gait_b;
  g.speed = 0.7;
  g.step_length = 0.45;
  s.b.walk_to(0.0, distance, 0.0, g);
  const double t_end = s.b.duration() + 0.5;
  s.finish(t_end);
  const Envelope carried{t0, t_on, 1e9, 1e9};
  shift_pelvis(s.rig, s.b.frames(), s.fps, {t0 - 0.5, t0 + 0.2, 1e9, 1e9}, [](double) { return Vec3{0, -0.12, 0}; });
  lean(s.b.frames(), s.fps, {t0 - 0.5, t0 + 0.2, 1e9, 1e9}, 0.45);
  const World wb = s.snap(s.b);
  // The actor's pelvis rides on the reactor's lower back, the trunk leaning on theirs.
  auto& fa = s.a.frames();
  for (size_t i = 0; i < fa.size(); ++i) {
    const double t = static_cast<double>(i) / s.fps, w = carried.weight(t);
    if (w == 0) continue;
    const WorldPose& pb = at_time(*wb, t, s.fps);
    const Vec3 seat = body_point(pb, joint::kPelvis, {0, 0.17, -0.22});
    const Vec3 now = fa[i].trans + s.rig.rest(0);
    fa[i].trans = fa[i].trans + (seat - now) * w;
    const BodyFrame carrier = body_frame(pb);
    fa[i].local[0] = nlerp(fa[i].local[0], Quat::about(carrier.left, 0.35) * yaw_rotation(std::atan2(carrier.forward.x, carrier.forward.z)), w);
  }
  // Knees around the carrier's hips, arms over their shoulders; then the carrier's hands go to
  // the knees where they ended up.
  for (Side side : {Side::kLeft, Side::kRight}) {
    leg_reach(s.rig, fa, s.fps, carried, side, on(wb, s.fps, joint::hip(side), sided(side, {0.14, -0.05, 0.12})));
    Reach r = make_reach(side, {t0 - 0.2, t_on - 0.3, 1e9, 1e9}, on(wb, s.fps, joint::shoulder(side), {0, -0.05, 0.1}), "grasp");
    r.pole = {0.7, 0.0, -0.2};
    s.reach(s.a, r);
  }
  const World wa = s.snap(s.a);
  for (Side side : {Side::kLeft, Side::kRight}) {
    s.reach(s.b, make_reach(side, {t0, t_on, 1e9, 1e9}, on(wa, s.fps, joint::knee(side), {0, 0, -0.02}), "grasp"));
  }
  s.templates = {"{b} carries {a} on their back.", "{a} climbs onto {b}'s back and {b} walks forward carrying them piggyback.",
                 "{b} crouches, {a} jumps on their back, and {b} carries {a} a few steps."};
}

void massage_shoulder(Scene& s) {
  s.b = Track(s.rig, s.fps, 0.0, 0.0, s.uniform(-0.2, 0.2));
  s.a = Track(s.rig, s.fps, s.uniform(-1.0, 1.0), -s.uniform(1.2, 2.0), 0.0);
  s.a.walk_to(std::sin(s.b.yaw()) * -0.45, std::cos(s.b.yaw()) * -0.45, s.b.yaw(), s.gait_a);
  const double t0 = s.a.duration();
  const int kneads = s.integer(3, 6);
  const double t1 = t0 + s.d(0.7), t2 = t1 + kneads * 0.6, t3 = t2 + s.d(0.7);
  s.finish(t3 + 0.3);
  lean(s.b.frames(), s.fps, {t0, t1, t2, t3}, 0.12);
  const World wb = s.snap(s.b);
  for (Side side : {Side::kLeft, Side::kRight}) {
    Reach r = make_reach(side, {t0, t1, t2, t3}, on(wb, s.fps, joint::shoulder(side), {-side_sign(side) * 0.04, 0.05, -0.03}), "grasp");
    r.oscillation_amplitude = 0.02;
    r.oscillation_hz = 1.6;
    s.reach(s.a, r);
  }
  s.words["times"] = kneads > 4 ? " for a while" : "";
  s.templates = {"{a} stands behind {b} and massages their shoulders{times}.", "{a} walks up behind {b} and rubs {b}'s shoulders with both hands.",
                 "{a} gives {b} a shoulder massage{times}."};
}

void massage_leg(Scene& s) {
  // The reactor sits on the floor from the start; the actor crouches by their legs.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, 0.0);
  const Side leg = s.side;
  s.a = Track(s.rig, s.fps, side_sign(leg) * s.uniform(1.2, 2.0), s.uniform(0.0, 1.5), -side_sign(leg) * kPi / 2);
  s.a.walk_to(side_sign(leg) * 0.55, 0.35, -side_sign(leg) * kPi / 2, s.gait_a);
  const double t0 = s.a.duration();
  const double t1 = t0 + s.d(1.0), t2 = t1 + s.uniform(2.0, 3.0), t3 = t2 + s.d(1.0);
  s.finish(t3 + 0.4);
  sit_on_floor(s.rig, s.b.frames(), s.fps, {-2, -1, 1e9, 1e9});
  // Low crouch over planted feet, trunk bowing towards the legs.
  shift_pelvis(s.rig, s.a.frames(), s.fps, {t0 - 0.2, t1, t2, t3}, [](double) { return Vec3{0, -0.38, -0.18}; }, 0.2);
  lean(s.a.frames(), s.fps, {t0 - 0.2, t1, t2, t3}, 0.45);
  const World wb = s.snap(s.b);
  for (Side side : {Side::kLeft, Side::kRight}) {
    Reach r = make_reach(side, {t0, t1, t2, t3}, on(wb, s.fps, joint::knee(leg), {side == leg ? 0.0 : -0.02, 0.07, side == Side::kLeft ? -0.08 : 0.04}), "grasp");
    r.oscillation_amplitude = 0.03;
    r.oscillation_axis = direction(wb, s.fps, t1, {0, 0, 1});
    r.oscillation_hz = 1.2;
    s.reach(s.a, r);
  }
  s.words["leg"] = side_word(leg);
  s.templates = {"{b} sits on the floor and {a} massages their {leg} leg.", "{a} kneels down next to {b} and rubs {b}'s knee with both hands.",
                 "{a} crouches beside the seated {b} and massages the {leg} leg."};
}

void hand_wrestling(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.55, 0.62), 0.4);
  const int bouts = s.integer(2, 3);
  const double t1 = t0 + 0.7, t2 = t1 + bouts * 1.0, t3 = t2 + 0.8;
  const bool a_wins = s.chance(0.5);
  s.finish(t3 + 0.3);
  for (Track* t : {&s.a, &s.b}) lean(t->frames(), s.fps, {t0, t1, t2, t3}, 0.18);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  const Target grip = midpoint(on(wa, s.fps, joint::kRightShoulder), on(wb, s.fps, joint::kRightShoulder), {0, -0.2, 0});
  const Vec3 lateral = direction(wa, s.fps, t1, {1, 0, 0});
  // Clasped hands rock across the line between them, then go down on the loser's side.
  const Target fight = [=](double t) {
    const double u = std::clamp((t - t1) / (t2 - t1), 0.0, 1.0);
    const double rock = 0.07 * std::sin(2 * kPi * bouts * u) * (1 - u);
    const double finish = (a_wins ? 1.0 : -1.0) * 0.18 * smoothstep((u - 0.7) / 0.3);
    return grip(t) + lateral * (rock + finish) + Vec3{0, -0.08 * smoothstep((u - 0.7) / 0.3), 0};
  };
  for (int who = 0; who < 2; ++who) {
    const World& self = who == 0 ? wa : wb;
    s.reach(who == 0 ? s.a : s.b, make_reach(Side::kRight, {t0, t1, t2 + 0.3, t3},
                                             [fight, self, fps = s.fps](double t) { return fight(t) + direction(self, fps, t, {0, 0, -0.035}); }, "grasp"));
  }
  s.words["winner"] = a_wins ? "{a}" : "{b}";
  s.templates = {"{a} and {b} clasp right hands and wrestle, and {winner} wins.", "two people hand wrestle standing face to face.",
                 "{a} and {b} lock hands and push against each other until {winner} forces the other's hand down."};
}

void chat(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(1.0, 1.4), 0.5);
  const int turns = s.integer(2, 4);
  double t = t0;
  for (int k = 0; k < turns; ++k) t += s.uniform(1.0, 1.6);
  s.finish(t + 0.5);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  double start = t0;
  for (int k = 0; k < turns; ++k) {
    const double len = s.uniform(1.0, 1.6);
    Track& speaker = k % 2 == 0 ? s.a : s.b;
    const World& self = k % 2 == 0 ? wa : wb;
    const World& listener = k % 2 == 0 ? wb : wa;
    const Side hand = s.chance(0.5) ? Side::kLeft : Side::kRight;
    Reach r = make_reach(hand, {start, start + 0.35, start + len - 0.35, start + len},
                         on(self, s.fps, joint::shoulder(hand), sided(hand, {s.uniform(-0.1, 0.1), -0.3, 0.3})), s.pick<std::string>({"open", "relaxed", "point"}));
    r.oscillation_amplitude = s.uniform(0.02, 0.05);
    r.oscillation_axis = Vec3{s.uniform(-1, 1), 1, s.uniform(-1, 1)};
    r.oscillation_hz = s.uniform(1.0, 2.0);
    s.reach(speaker, r);
    look_at(s.rig, speaker.frames(), s.fps, Envelope::span(start, start + len, 0.3), on(listener, s.fps, joint::kHead, {0, s.uniform(-0.2, 0.05), 0}));
    start += len;
  }
  s.words["turns"] = turns > 3 ? " for a while" : "";
  s.templates = {"{a} and {b} stand and chat with each other{turns}.", "two people talk, gesturing with their hands as they take turns speaking.",
                 "{a} {approach}talks to {b}, and {b} answers with gestures."};
}

void pat_on_cheek(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.52, 0.6));
  const int pats = s.integer(1, 3);
  const double t1 = t0 + s.d(0.6), t2 = t1 + pats * 0.4 + 0.2, t3 = t2 + s.d(0.5);
  s.finish(t3 + 0.3);
  const Side theirs = other(s.side);
  lean(s.b.frames(), s.fps, {t1 - 0.2, t1 + 0.2, t2, t3}, 0, side_sign(s.side) * 0.1);
  const World wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0, t1, t2, t3}, on(wb, s.fps, joint::kHead, sided(theirs, {0.1, -0.04, 0.04})), "open");
  r.oscillation_amplitude = 0.025;
  r.oscillation_axis = direction(wb, s.fps, t1, sided(theirs, {1, 0, 0}));
  r.oscillation_hz = 2.5;
  s.reach(s.a, r);
  s.words["hand"] = side_word(s.side);
  s.words["times"] = times_word(pats);
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} {approach}gently pats {b} on the cheek{end}.", "{a} pats {b}'s cheek {times} with the {hand} hand{end}.",
                 "{a} reaches out and touches {b}'s face with a light pat{end}."};
}

void thumb_up(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(1.0, 2.0), 0.3) + s.uniform(0.1, 0.4);
  const double t1 = t0 + s.d(0.5), t2 = t1 + s.uniform(0.8, 1.6), t3 = t2 + s.d(0.5);
  const bool back = s.chance(0.4);
  s.finish(t3 + 0.6);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0, t1, t2, t3}, on(wa, s.fps, joint::shoulder(s.side), sided(s.side, {0.05, -0.12, 0.38})), "thumb_up");
  s.reach(s.a, r);
  if (back) s.reach(s.b, make_reach(Side::kRight, {t0 + 0.4, t1 + 0.4, t2 + 0.3, t3 + 0.4}, on(wb, s.fps, joint::kRightShoulder, {-0.05, -0.12, 0.38}), "thumb_up"));
  s.words["hand"] = side_word(s.side);
  s.words["back"] = back ? " and {b} gives one back" : "";
  s.templates = {"{a} gives {b} a thumbs up{back}.", "{a} holds out the {hand} hand with the thumb raised towards {b}{back}.",
                 "{a} shows {b} a thumbs up to say well done{back}."};
}

void touch_head(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.5, 0.58));
  const double t1 = t0 + s.d(0.7), t2 = t1 + s.uniform(0.8, 1.6), t3 = t2 + s.d(0.6);
  s.finish(t3 + 0.3);
  lean(s.b.frames(), s.fps, {t0 + 0.2, t1, t2, t3}, 0.15);
  const World wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0, t1, t2, t3}, on(wb, s.fps, joint::kHead, {0, 0.13, 0.0}), "open");
  r.oscillation_amplitude = 0.025;
  r.oscillation_axis = direction(wb, s.fps, t1, {1, 0, 0});
  r.oscillation_hz = 1.8;
  r.pole = {0.5, -0.3, -0.2};
  s.reach(s.a, r);
  s.words["hand"] = side_word(s.side);
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} {approach}touches the top of {b}'s head{end}.", "{a} puts the {hand} hand on {b}'s head and strokes it{end}.",
                 "{b} bows slightly and {a} pats their head{end}."};
}

void imitate(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(1.3, 1.9), 0.3);
  const int move = s.integer(0, 3);
  const double lag = s.uniform(0.9, 1.4);
  const double t1 = t0 + s.d(1.0), t2 = t1 + s.uniform(0.6, 1.2), t3 = t2 + s.d(1.0);
  s.finish(t3 + lag + 0.3);
  for (int who = 0; who < 2; ++who) {
    Track& t = who == 0 ? s.a : s.b;
    const World w = s.snap(t);
    const double o = who * lag;
    const Envelope e{t0 + o, t1 + o, t2 + o, t3 + o};
    for (Side side : {Side::kLeft, Side::kRight}) {
      // Hands travel on arcs through a point out to the side (a straight line from the hip to
      // above the head would fold the elbow through the shoulder).
      Vec3 off, via;
      std::string shape = "open";
      if (move == 0) { off = sided(side, {0.1, 0.6, 0.05}); via = sided(side, {0.55, 0.1, 0.1}); }   // both arms up
      else if (move == 1) { off = sided(side, {0.6, 0.0, 0.05}); via = sided(side, {0.45, -0.25, 0.15}); }  // arms out
      else if (move == 2) { off = sided(side, {-0.1, 0.3, 0.05}); via = sided(side, {0.5, 0.2, 0.05}); shape = "relaxed"; }  // hands on head
      else if (side == s.side) { off = sided(side, {0.05, -0.1, 0.5}); via = sided(side, {0.05, -0.35, 0.35}); }  // one arm forward
      else continue;
      const Side limb = who == 0 ? side : other(side);  // the imitator copies like a mirror
      auto mirror = [who](const Vec3& v) { return who == 0 ? v : Vec3{-v.x, v.y, v.z}; };
      const Target goal = on(w, s.fps, joint::shoulder(limb), mirror(off)), arc = on(w, s.fps, joint::shoulder(limb), mirror(via));
      const double in = (e.arrive - e.start) / 2, out = (e.end - e.leave) / 2;
      Reach r = keyed_reach(limb, {{e.start + in, arc, "relaxed"}, {e.arrive, goal, shape}, {e.leave, goal, shape}, {e.leave + out, arc, "relaxed"}},
                            in, out);
      if (move == 2) r.pole = {0.8, 0.3, 0.0};
      s.reach(t, r);
    }
  }
  const std::vector<std::string> what = {"raising both arms above the head", "stretching both arms out to the sides",
                                         "putting both hands on the head", "holding one arm straight out in front"};
  s.words["what"] = what[static_cast<size_t>(move)];
  s.params["move"] = what[static_cast<size_t>(move)];
  s.templates = {"{b} imitates {a}, {what}.", "{a} makes a pose, {what}, and {b} copies it.",
                 "{a} is {what} and {b} mirrors the movement a moment later."};
}

void kiss_on_cheek(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.42, 0.48));
  const Side cheek = s.chance(0.5) ? Side::kLeft : Side::kRight;  // the reactor's cheek
  const double t1 = t0 + s.d(0.8), t2 = t1 + s.uniform(0.5, 1.0), t3 = t2 + s.d(0.8);
  s.finish(t3 + 0.3);
  // The reactor offers the cheek; the actor leans in and turns the face to it.
  look_at(s.rig, s.b.frames(), s.fps, {t0 + 0.2, t1, t2, t3}, on(s.snap(s.b), s.fps, joint::kHead, sided(cheek, {-0.8, -0.1, 0.3})));
  lean(s.a.frames(), s.fps, {t0, t1, t2, t3}, 0.3, -side_sign(cheek) * 0.1);
  const World wb = s.snap(s.b);
  look_at(s.rig, s.a.frames(), s.fps, {t0, t1, t2, t3}, on(wb, s.fps, joint::kHead, sided(cheek, {0.09, -0.04, 0.03})));
  for (Side side : {Side::kLeft, Side::kRight}) {
    s.reach(s.a, make_reach(side, {t0, t1, t2, t3}, on(wb, s.fps, joint::shoulder(other(side)), {0, -0.02, 0.05}), "open"));
  }
  s.words["cheek"] = side_word(cheek);
  maybe_walk_away(s, t3 + 0.3);
  s.templates = {"{a} {approach}kisses {b} on the cheek{end}.", "{a} holds {b} by the shoulders and kisses their {cheek} cheek{end}.",
                 "{b} turns their head and {a} leans in for a kiss on the cheek{end}."};
}

void help_up(Scene& s) {
  s.b = Track(s.rig, s.fps, 0.0, 0.0, 0.0);
  const double stand_z = 0.85;
  s.a = Track(s.rig, s.fps, s.uniform(-1.0, 1.0), stand_z + s.uniform(1.0, 2.0), kPi);
  s.a.walk_to(0.0, stand_z, kPi, s.gait_a);
  const double t0 = s.a.duration();
  const double t1 = t0 + s.d(0.8), t_rise = t1 + 0.3, t2 = t_rise + s.d(1.4);
  s.finish(t2 + 0.8);
  sit_on_floor(s.rig, s.b.frames(), s.fps, {-2, -1, t_rise, t2});
  lean(s.b.frames(), s.fps, {t_rise, t_rise + 0.5, t_rise + 0.7, t2}, 0.35);
  lean(s.a.frames(), s.fps, {t0, t1, t_rise, t2}, 0.6);
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  // Hands clasp between them, nearer the one sitting; the grip rises with them.
  const Side hand = s.side, theirs = other(s.side);
  const Target a_shoulder = on(wa, s.fps, joint::shoulder(hand)), b_shoulder = on(wb, s.fps, joint::shoulder(theirs));
  const Target grip = [a_shoulder, b_shoulder](double t) { return a_shoulder(t) * 0.35 + b_shoulder(t) * 0.65 + Vec3{0, -0.1, 0}; };
  s.reach(s.a, make_reach(hand, {t0 - 0.2, t1, t2 - 0.3, t2 + 0.6}, grip, "grasp"));
  s.reach(s.b, make_reach(theirs, {t0, t1, t2 - 0.3, t2 + 0.6}, grip, "grasp"));
  s.words["hand"] = side_word(hand);
  s.templates = {"{b} is sitting on the ground and {a} helps them up.", "{a} offers the {hand} hand to {b}, who is sitting, and pulls them to their feet.",
                 "{a} grabs {b}'s hand and helps {b} stand up from the floor."};
}

void cover_mouth(Scene& s) {
  // From beside and slightly behind, the actor puts a hand over the reactor's mouth.
  s.b = Track(s.rig, s.fps, 0.0, 0.0, s.uniform(-0.2, 0.2));
  const Side where = s.chance(0.5) ? Side::kLeft : Side::kRight;  // the reactor's side
  s.a = Track(s.rig, s.fps, side_sign(where) * s.uniform(1.0, 1.6), -s.uniform(0.5, 1.5), 0.0);
  s.a.walk_to(side_sign(where) * 0.4, -0.15, s.b.yaw() - side_sign(where) * 0.5, s.gait_a);
  s.side = other(where);
  const double t0 = s.a.duration();
  const double t1 = t0 + s.d(0.5), t2 = t1 + s.uniform(1.0, 2.0), t3 = t2 + s.d(0.6);
  s.finish(t3 + 0.3);
  lean(s.b.frames(), s.fps, {t1 - 0.2, t1 + 0.2, t2, t3}, -0.12);
  const World wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0, t1, t2, t3}, on(wb, s.fps, joint::kHead, {0, -0.08, 0.12}), "open");
  r.pole = {0.6, -0.3, -0.3};
  s.reach(s.a, r);
  s.words["hand"] = side_word(s.side);
  s.templates = {"{a} covers {b}'s mouth with a hand.", "{a} steps beside {b} and puts the {hand} hand over {b}'s mouth.",
                 "{a} silences {b} by covering their mouth."};
}

void look_back(Scene& s) {
  // The actor walks away from the reactor, stops and looks back over a shoulder at them.
  s.a = Track(s.rig, s.fps, 0.0, 0.0, 0.0);
  s.b = Track(s.rig, s.fps, s.uniform(-0.3, 0.3), -s.uniform(0.7, 1.2), s.uniform(-0.3, 0.3));
  const double len = s.uniform(1.2, 2.5);
  s.a.walk_to(0.0, len, 0.0, s.gait_a);
  const double t0 = s.a.duration();
  const Side over = s.side;
  const double t1 = t0 + s.d(0.8), t2 = t1 + s.uniform(0.8, 1.6), t3 = t2 + s.d(0.8);
  const bool calls = s.chance(0.4);
  s.finish(t3 + 0.4);
  lean(s.a.frames(), s.fps, {t0 - 0.2, t1, t2, t3}, 0, 0, side_sign(over) * 0.55);
  const World wb = s.snap(s.b);
  look_at(s.rig, s.a.frames(), s.fps, {t0 - 0.1, t1, t2, t3}, on(wb, s.fps, joint::kHead));
  if (calls) {
    const World wb2 = s.snap(s.b);
    Reach r = make_reach(Side::kRight, {t0 - 0.8, t0 - 0.3, t1, t1 + 0.5}, on(wb2, s.fps, joint::kRightShoulder, {-0.2, 0.4, 0.1}), "wave");
    r.oscillation_amplitude = 0.08;
    r.oscillation_axis = direction(wb2, s.fps, t0, {1, 0, 0});
    s.reach(s.b, r);
  }
  s.words["over"] = side_word(over);
  s.words["call"] = calls ? "{b} waves and " : "";
  s.templates = {"{a} walks away from {b}, then stops and looks back at them.", "{call}{a} turns to look back over the {over} shoulder at {b}.",
                 "after a few steps {a} glances back at {b}."};
}

void block(Scene& s) {
  const double t0 = standard_approach(s, s.uniform(0.68, 0.78));
  const Side guard = other(s.side);  // the reactor's forearm that meets the punch
  const double punch = s.d(0.3), t_hit = t0 + 0.3 + punch;
  s.finish(t_hit + 1.0);
  const World wb0 = s.snap(s.b);
  // The guard goes up just before the punch lands, forearm across the face.
  Reach guard_up = make_reach(guard, {t_hit - 0.35, t_hit - 0.05, t_hit + 0.3, t_hit + 0.8},
                              on(wb0, s.fps, joint::kHead, sided(guard, {0.02, 0.05, 0.25})), "fist");
  guard_up.pole = {0.8, -0.3, 0.1};
  s.reach(s.b, guard_up);
  lean(s.b.frames(), s.fps, {t_hit - 0.2, t_hit + 0.1, t_hit + 0.3, t_hit + 0.8}, -0.12);
  const World wb = s.snap(s.b);
  Reach r = make_reach(s.side, {t0 + 0.3, t_hit, t_hit + 0.05, t_hit + 0.6}, on(wb, s.fps, joint::elbow(guard), {0, 0.05, 0.1}), "fist");
  r.shape_moving = hand_shape("fist");
  s.reach(s.a, r);
  s.words["hand"] = side_word(s.side);
  s.words["guard"] = side_word(guard);
  maybe_walk_away(s, t_hit + 1.0);
  s.templates = {"{a} {approach}throws a punch and {b} blocks it{end}.", "{b} raises the {guard} arm to block {a}'s {hand}-handed punch{end}.",
                 "{a} tries to hit {b}, who blocks with a forearm{end}."};
}

void fly_kiss(Scene& s) {
  const double d0 = s.uniform(1.5, 3.0);
  s.b = Track(s.rig, s.fps, s.uniform(-0.4, 0.4), d0, kPi + s.uniform(-0.3, 0.3));
  face_partner(s, s.b, s.a);
  const double t0 = s.uniform(0.3, 0.6);
  const double t1 = t0 + s.d(0.5), t2 = t1 + 0.3, t3 = t2 + s.d(0.5), t4 = t3 + 0.4, t5 = t4 + s.d(0.6);
  const bool catches = s.chance(0.5);
  s.finish(t5 + (catches ? 1.2 : 0.3));
  const World wa = s.snap(s.a), wb = s.snap(s.b);
  const Target mouth = on(wa, s.fps, joint::kHead, sided(s.side, {0.04, -0.08, 0.17}));
  const Target b_head = on(wb, s.fps, joint::kHead);
  const Target a_shoulder = on(wa, s.fps, joint::shoulder(s.side));
  const Target blown = [=](double t) {
    const Vec3 sh = a_shoulder(t);
    return sh + (b_head(t) - sh).normalized() * 0.65;
  };
  s.reach(s.a, keyed_reach(s.side, {{t1, mouth, "paper"}, {t2, mouth, "paper"}, {t3, blown, "open"}, {t4, blown, "open"}}, t1 - t0, t5 - t4));
  if (catches) {
    s.reach(s.b, keyed_reach(Side::kRight, {{t4, on(wb, s.fps, joint::kRightShoulder, {-0.1, 0.2, 0.4}), "grasp"},
                                            {t4 + 0.2, on(wb, s.fps, joint::kRightShoulder, {-0.1, 0.2, 0.4}), "fist"},
                                            {t4 + 0.7, on(wb, s.fps, joint::kSpine3, {0.08, 0.02, 0.15}), "fist"},
                                            {t5 + 0.5, on(wb, s.fps, joint::kSpine3, {0.08, 0.02, 0.15}), "fist"}},
                             t4 - t3, 0.6));
  }
  s.words["hand"] = side_word(s.side);
  s.words["catch"] = catches ? " and {b} catches it and holds it to the chest" : "";
  s.templates = {"{a} blows a kiss to {b}{catch}.", "{a} kisses the {hand} hand and sends the kiss to {b}{catch}.",
                 "from a distance {a} blows {b} a kiss{catch}."};
}

using ActionFn = void (*)(Scene&);
const ActionFn kActions[kSynthActions] = {
    hug, handshake, wave, grab, hit, kick, posing, push, pull, sit_on_leg,
    slap, pat_on_back, point_finger, walk_towards, knock_over, step_on_foot, high_five, chase, whisper, support,
    rock_paper_scissors, dance, link_arms, shoulder_to_shoulder, bend, carry_on_back, massage_shoulder, massage_leg, hand_wrestling, chat,
    pat_on_cheek, thumb_up, touch_head, imitate, kiss_on_cheek, help_up, cover_mouth, look_back, block, fly_kiss};

std::string fill(std::string text, const std::map<std::string, std::string>& words) {
  // A slot's text may hold slots itself ({back} -> "... {b} ..."): a few passes.
  for (int pass = 0; pass < 4; ++pass) {
    bool changed = false;
    for (const auto& [key, value] : words) {
      const std::string tag = "{" + key + "}";
      for (size_t at = text.find(tag); at != std::string::npos; at = text.find(tag, at + value.size())) {
        text.replace(at, tag.size(), value);
        changed = true;
      }
    }
    if (!changed) break;
  }
  if (text.find('{') != std::string::npos) throw std::logic_error("synthetic text has a slot no word fills: " + text);
  if (!text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return text;
}

// Rotates and moves a whole scene about the vertical axis through the origin.
void place(std::vector<Pose>& poses, const Rig& rig, double yaw, double x, double z) {
  const Quat q = yaw_rotation(yaw);
  for (Pose& p : poses) {
    const Vec3 root = q.rotate(p.trans + rig.rest(0));
    p.trans = root + Vec3{x, 0, z} - rig.rest(0);
    p.local[0] = (q * p.local[0]).normalized();
  }
}

}  // namespace

namespace {
SynthSequence choreograph_once(const Rig& rig, int64_t action, uint64_t seed, double fps);
}  // namespace

double synth_min_pelvis_distance(int64_t action) {
  switch (action) {
    case 0: case 18: case 34: return 0.25;  // hug, whisper, kiss on cheek
    case 9: return 0.15;                     // sit on leg
    case 25: return 0.10;                           // carry on back
    case 35: return 0.50;                           // help up: one of them sits on the floor
    default: return 0.30;
  }
}

SynthSequence choreograph(const Rig& rig, int64_t action, uint64_t seed, double fps) {
  if (action < 0 || action >= kSynthActions) {
    throw DataError("synthetic action " + std::to_string(action) + " is not in 0.." + std::to_string(kSynthActions - 1));
  }
  // Sequences are 2-10 s: a draw whose choreography runs longer is drawn again (from a seed
  // derived from this one) rather than cut, which could cut off what the text describes.
  for (uint64_t redraw = 0;; ++redraw) {
    SynthSequence out = choreograph_once(rig, action, redraw == 0 ? seed : seed ^ (0x9E3779B97F4A7C15ull * redraw), fps);
    if (out.people[0].size() <= static_cast<size_t>(std::llround(10.0 * fps)) || redraw == 20) {
      if (out.people[0].size() > static_cast<size_t>(std::llround(10.0 * fps))) {
        for (auto& p : out.people) p.resize(static_cast<size_t>(std::llround(10.0 * fps)));
      }
      return out;
    }
  }
}

namespace {

SynthSequence choreograph_once(const Rig& rig, int64_t action, uint64_t seed, double fps) {
  Scene s(rig, fps, seed);
  s.side = s.chance(0.7) ? Side::kRight : Side::kLeft;
  s.reps = s.integer(1, 3);
  s.tempo = s.uniform(0.8, 1.25);
  s.gait_a.speed = s.uniform(0.9, 1.3);
  s.gait_b.speed = s.uniform(0.9, 1.3);
  s.gait_a.step_length = s.uniform(0.5, 0.65);
  s.gait_b.step_length = s.uniform(0.5, 0.65);
  s.words = {{"approach", ""}, {"end", ""}};
  // Idle hand shapes before the choreography's own.
  s.a.hold(s.uniform(0.1, 0.5));
  s.b.hold(s.a.duration());
  kActions[action](s);
  // Equal lengths (the last frames held as they are: layers may still be on), at least 2 s
  // (about Inter-X's shortest).
  const size_t frames = std::max({s.a.size(), s.b.size(), static_cast<size_t>(std::llround(2.0 * fps)) + 1});
  for (Track* t : {&s.a, &s.b}) t->frames().resize(frames, t->frames().back());

  SynthSequence out;
  out.action = action;
  out.fps = fps;
  out.min_pelvis_distance = synth_min_pelvis_distance(action);
  const bool actor_first = s.chance(0.7);
  std::vector<Pose> people[2] = {actor_first ? s.a.frames() : s.b.frames(), actor_first ? s.b.frames() : s.a.frames()};
  const uint64_t idle_seed = s.rng();
  for (int p = 0; p < 2; ++p) {
    idle_motion(people[p], fps, idle_seed + static_cast<uint64_t>(p), s.uniform(0.6, 1.4));
  }
  const double yaw = s.uniform(-kPi, kPi), x = s.uniform(-1.0, 1.0), z = s.uniform(-1.0, 1.0);
  for (int p = 0; p < 2; ++p) {
    place(people[p], rig, yaw, x, z);
    out.people[static_cast<size_t>(p)] = std::move(people[p]);
  }
  // Texts: the three templates in a random order, one of them with the ordinal names (which say
  // who initiates: P1 is "the first person"), the other two with neutral names drawn at random.
  const std::string first = actor_first ? "the first person" : "the second person";
  const std::string second = actor_first ? "the second person" : "the first person";
  const std::vector<std::pair<std::string, std::string>> neutral = {
      {"one person", "the other person"}, {"a person", "another person"}, {"someone", "their partner"},
      {"someone", "the other person"}, {"a person", "the other person"}, {"one person", "their partner"}};
  std::vector<size_t> order = {0, 1, 2};
  std::shuffle(order.begin(), order.end(), s.rng);
  const size_t ordinal = static_cast<size_t>(s.integer(0, 2));
  const size_t n1 = static_cast<size_t>(s.integer(0, static_cast<int>(neutral.size()) - 1));
  const size_t n2 = (n1 + 1 + static_cast<size_t>(s.integer(0, static_cast<int>(neutral.size()) - 2))) % neutral.size();
  // A symmetric subject ("{a} and {b} shake hands") is often written collectively, as Inter-X's
  // annotators do: "two people shake hands". Drawn after the motion, so motions do not change.
  const std::vector<std::string> collective = {"two people", "the two people", "both people"};
  for (size_t k = 0; k < 3; ++k) {
    std::map<std::string, std::string> w = s.words;
    const auto& names = k == ordinal ? std::pair<std::string, std::string>{first, second} : neutral[k == 0 || (k == 1 && ordinal == 0) ? n1 : n2];
    w["a"] = names.first;
    w["b"] = names.second;
    std::string text = s.templates.at(order[k]);
    const std::string pair = "{a} and {b} ";
    if (k != ordinal && text.rfind(pair, 0) == 0 && s.chance(0.5)) text = s.pick(collective) + " " + text.substr(pair.size());
    out.texts.push_back(fill(text, w));
  }
  s.params["actor"] = actor_first ? "P1" : "P2";
  s.params["side"] = side_word(s.side);
  s.params["reps"] = s.reps;
  s.params["tempo"] = s.tempo;
  out.parameters = s.params;
  return out;
}

}  // namespace

}  // namespace interact2ar::synth

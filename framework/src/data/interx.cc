#include "interact2ar/data/interx.h"
#include "interact2ar/suggest.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <ATen/ATen.h>

#include <algorithm>
#include <set>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <tuple>
#include <utility>

#include "interact2ar/files.h"
#include "interact2ar/parallel.h"
#include "interact2ar/utf8.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/progress.h"
#include "interact2ar/threads.h"

namespace interact2ar::data {

namespace fs = std::filesystem;

namespace {

constexpr uint32_t kCacheMagic = 0x58413249;  // "I2AX"
constexpr uint32_t kCacheVersion = 2;

uint64_t fnv1a(const std::string& s, uint64_t h = 0xCBF29CE484222325ull) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001B3ull;
  }
  return h;
}

std::vector<std::string> read_lines(const fs::path& path) {
  std::istringstream in(read_text_file(path));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    size_t start = 0;
    while (start < line.size() && (line[start] == ' ' || line[start] == '\t')) ++start;
    if (start < line.size()) lines.push_back(line.substr(start));
  }
  return lines;
}

// One person's axis-angle parameters [T, 52, 3] (root, 21 body, 15 left, 15 right) and trans [T, 3].
void read_person(const fs::path& file, at::Tensor* axis_angles, at::Tensor* trans) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw SequenceProblem("missing_motion", "missing file", file.string());
  io::NpzArchive a;
  try {
    a = io::read_npz(file);
  } catch (const Error& e) {
    throw SequenceProblem("bad_motion", e.message(), file.string());
  }
  auto get = [&](const char* key, int64_t joints) {
    try {
      const io::NpyArray& arr = io::npz_get(a, key, file);
      at::Tensor t = io::npz_tensor(a, key, file).to(at::kFloat);
      if (t.dim() == 2 && t.size(1) == 3 * joints) t = t.view({t.size(0), joints, 3});
      if (t.dim() == 2 && joints == 1 && t.size(1) == 3) t = t.unsqueeze(1);
      if (t.dim() != 3 || t.size(1) != joints || t.size(2) != 3) {
        std::string shape;
        for (int64_t s : arr.shape) shape += (shape.empty() ? "" : ", ") + std::to_string(s);
        throw SequenceProblem("bad_motion", std::string(key) + " has shape (" + shape + "), expected (T, " +
                                                std::to_string(joints) + ", 3) or (T, " + std::to_string(3 * joints) + ")",
                              file.string());
      }
      return t;
    } catch (const SequenceProblem&) {
      throw;
    } catch (const Error& e) {
      throw SequenceProblem("bad_motion", e.message(), file.string());
    }
  };
  const at::Tensor root = get("root_orient", 1), body = get("pose_body", 21), left = get("pose_lhand", 15),
                   right = get("pose_rhand", 15);
  at::Tensor t = get("trans", 1).squeeze(1);
  const int64_t T = root.size(0);
  if (body.size(0) != T || left.size(0) != T || right.size(0) != T || t.size(0) != T) {
    throw SequenceProblem("bad_motion", "parameter arrays have different lengths", file.string());
  }
  *axis_angles = at::cat({root, body, left, right}, 1);
  *trans = t;
}

std::string default_cache_dir(const std::string& root) {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const fs::path base = xdg ? fs::path(xdg) : home ? fs::path(home) / ".cache" : fs::temp_directory_path();
  std::error_code ec;
  const std::string canonical = fs::weakly_canonical(root, ec).string();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(canonical)));
  return (base / "interact2ar" / "datasets" / hex).string();
}

// --- cache file: a flat binary record per sequence -------------------------------------------
// Written straight to the file (a dataset's cache is gigabytes: no copy of it in memory).
class CacheWriter {
 public:
  explicit CacheWriter(const fs::path& path) : out_(path, std::ios::binary | std::ios::trunc) {}
  bool ok() const { return static_cast<bool>(out_); }
  void u64(uint64_t v) { bytes(&v, 8); }
  void str(const std::string& s) {
    u64(s.size());
    bytes(s.data(), s.size());
  }
  void bytes(const void* p, size_t n) {
    out_.write(static_cast<const char*>(p), static_cast<std::streamsize>(n));
    pos_ += n;
  }
  void pad64() {
    static const char zeros[64] = {0};
    bytes(zeros, (64 - pos_ % 64) % 64);
  }
  void close() { out_.close(); }

 private:
  std::ofstream out_;
  size_t pos_ = 0;
};

// Float blocks start on 64-byte boundaries so a memory-mapped cache can hand them out as tensors.
// A read-only file mapped copy-on-write: tensors made from it may even be modified in place.
struct MappedFile {
  char* data = nullptr;
  size_t size = 0;
  ~MappedFile() {
    if (data) munmap(data, size);
  }
};

std::shared_ptr<MappedFile> map_file(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return nullptr;
  struct stat st {};
  auto file = std::make_shared<MappedFile>();
  if (::fstat(fd, &st) == 0 && st.st_size > 0) {
    void* p = mmap(nullptr, static_cast<size_t>(st.st_size), PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
    if (p != MAP_FAILED) {
      file->data = static_cast<char*>(p);
      file->size = static_cast<size_t>(st.st_size);
    }
  }
  ::close(fd);
  return file->data ? file : nullptr;
}

struct Reader {
  const char* data;
  size_t size;
  size_t pos = 0;
  bool ok = true;
  uint64_t u64() {
    uint64_t v = 0;
    if (pos + 8 > size) { ok = false; return 0; }
    std::memcpy(&v, data + pos, 8);
    pos += 8;
    return v;
  }
  std::string str() {
    const uint64_t n = u64();
    if (!ok || n > size - pos) { ok = false; return ""; }
    std::string s(data + pos, n);
    pos += n;
    return s;
  }
  // The address of n bytes at the next 64-byte boundary, or nullptr past the end.
  const char* block(size_t n) {
    pos += (64 - pos % 64) % 64;
    if (pos > size || n > size - pos) { ok = false; return nullptr; }
    const char* p = data + pos;
    pos += n;
    return p;
  }
};

void write_split_cache(const fs::path& path, const DatasetSplit& split, uint64_t key) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  CacheWriter w(tmp);
  if (!w.ok()) throw IoError("cannot write cache", tmp.string());
  w.u64((static_cast<uint64_t>(kCacheVersion) << 32) | kCacheMagic);
  w.u64(key);
  w.u64(split.sequences.size());
  for (const MotionSequence& s : split.sequences) {
    w.str(s.id);
    w.u64(static_cast<uint64_t>(s.action));
    w.u64(static_cast<uint64_t>(s.source_frames));
    w.u64(s.texts.size());
    for (const std::string& t : s.texts) w.str(t);
    w.u64(static_cast<uint64_t>(s.motion.size(0)));
    w.u64(static_cast<uint64_t>(s.motion.size(1)));
    w.pad64();
    w.bytes(s.world_offset.contiguous().data_ptr(), 3 * sizeof(float));
    w.pad64();
    const at::Tensor m = s.motion.contiguous();
    w.bytes(m.data_ptr(), static_cast<size_t>(m.numel()) * sizeof(float));
  }
  const nlohmann::json meta = {{"problems", split.problems.counts}, {"examples", split.problems.examples},
                               {"excluded_short", split.excluded_short}, {"cropped", split.cropped}};
  w.str(meta.dump());
  const bool good = w.ok();
  w.close();
  if (!good) {
    fs::remove(tmp, ec);
    throw IoError("cache write failed (disk full?)", tmp.string());
  }
  fs::rename(tmp, path, ec);
  if (ec) throw IoError("cannot rename cache into place: " + ec.message(), path.string());
}

// Sequences share the mapping: each tensor keeps it alive, nothing is copied.
// A record's fixed part: id length, action, source frames, text count, T, P (8 bytes each).
constexpr uint64_t kMinCacheRecordBytes = 6 * 8;

// The meta record's counters, each of its expected type; false when any is not.
bool read_cache_meta(const std::string& text, DatasetSplit* split) {
  const nlohmann::json meta = nlohmann::json::parse(text, nullptr, false);
  if (!meta.is_object()) return false;
  try {
    split->problems.counts = meta.at("problems").get<std::map<std::string, int64_t>>();
    split->problems.examples = meta.at("examples").get<std::vector<std::string>>();
    split->excluded_short = meta.at("excluded_short").get<int64_t>();
    split->cropped = meta.at("cropped").get<int64_t>();
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  return true;
}

bool deserialize_split(const std::shared_ptr<MappedFile>& file, uint64_t key, size_t action_count,
                       DatasetSplit* split) {
  Reader r{file->data, file->size};
  if (r.u64() != ((static_cast<uint64_t>(kCacheVersion) << 32) | kCacheMagic) || r.u64() != key) return false;
  const uint64_t n = r.u64();
  if (!r.ok || n > file->size / kMinCacheRecordBytes) return false;
  auto keep = [file](void*) {};
  split->sequences.resize(n);
  for (MotionSequence& s : split->sequences) {
    s.id = r.str();
    s.action = static_cast<int64_t>(r.u64());
    s.source_frames = static_cast<int64_t>(r.u64());
    const uint64_t texts = r.u64();
    if (!r.ok || texts > 1000 || s.action < 0 || s.action >= static_cast<int64_t>(action_count) ||
        s.source_frames <= 0)
      return false;
    for (uint64_t i = 0; i < texts; ++i) s.texts.push_back(r.str());
    const auto T = static_cast<int64_t>(r.u64()), P = static_cast<int64_t>(r.u64());
    if (!r.ok || T <= 0 || P <= 0 || T > (1 << 24) || P > 64) return false;
    const char* offset = r.block(3 * sizeof(float));
    const char* motion = r.block(static_cast<size_t>(T * P * motion::kFeatures) * sizeof(float));
    if (!offset || !motion) return false;
    s.world_offset = at::from_blob(const_cast<char*>(offset), {3}, keep, at::kFloat);
    s.motion = at::from_blob(const_cast<char*>(motion), {T, P, motion::kFeatures}, keep, at::kFloat);
  }
  const std::string meta_text = r.str();
  return r.ok && read_cache_meta(meta_text, split);
}

// The cache key: the options that change preprocessing, and size + mtime of every input file.
uint64_t cache_key(const InterXOptions& o, const std::string& split, const std::vector<std::string>& ids) {
  nlohmann::json relevant = {{"source_fps", o.source_fps}, {"target_fps", o.target_fps}, {"min_frames", o.min_frames},
                             {"max_frames", o.max_frames}, {"on_problem", o.on_problem}, {"split", split},
                             {"format", kCacheVersion}};
  uint64_t h = fnv1a(relevant.dump());
  const fs::path root = o.root;
  auto mix_file = [&](const fs::path& p) {
    struct stat st {};
    if (::stat(p.c_str(), &st) == 0) {
      h = fnv1a(std::to_string(st.st_size) + ":" + std::to_string(st.st_mtim.tv_sec) + "." +
                    std::to_string(st.st_mtim.tv_nsec),
                h);
    } else {
      h = fnv1a("missing", h);
    }
  };
  mix_file(root / "splits" / (split + ".txt"));
  for (const std::string& id : ids) {
    h = fnv1a(id, h);
    mix_file(root / "motions" / id / "P1.npz");
    mix_file(root / "motions" / id / "P2.npz");
    mix_file(root / "texts" / (id + ".txt"));
  }
  return h;
}

}  // namespace

SequenceProblem::SequenceProblem(std::string kind, std::string message, const std::string& file)
    : DataError(std::move(message)), kind_(std::move(kind)) {
  set_file(file);
}
SequenceProblem::~SequenceProblem() = default;

InterXOptions InterXOptions::read(OptionReader& r) {
  InterXOptions o;
  o.root = r.require<std::string>("root", "dataset folder (motions/, texts/, splits/)");
  o.source_fps = r.get<int64_t>("source_fps", o.source_fps, "frame rate of the files", Bounds::at_least(1));
  o.target_fps = r.get<int64_t>("target_fps", o.target_fps, "frame rate after downsampling; divides source_fps",
                                Bounds::at_least(1));
  if (o.source_fps % o.target_fps != 0) {
    r.fail("target_fps", "target_fps " + std::to_string(o.target_fps) + " does not divide source_fps " +
                             std::to_string(o.source_fps));
  }
  o.min_frames = r.get<int64_t>("min_frames", o.min_frames, "shorter sequences are excluded", Bounds::at_least(1));
  o.max_frames = r.get<int64_t>("max_frames", o.max_frames, "longer sequences are cropped", Bounds::at_least(1));
  if (o.max_frames < o.min_frames) r.fail("max_frames", "max_frames must be >= min_frames");
  o.on_problem = r.choice("on_problem", o.on_problem, {"error", "skip"},
                          "a broken sequence stops the load (error) or is skipped and counted (skip)");
  o.use_cache = r.get<bool>("cache", o.use_cache, "keep a processed copy for fast reloads");
  o.cache_dir = r.get<std::string>("cache_dir", o.cache_dir, "\"\" = ~/.cache/interact2ar/datasets/<hash of root>");
  o.splits = r.get<std::vector<std::string>>("splits", o.splits, "splits to load");
  o.actions = r.get<std::vector<std::string>>("actions", o.actions, "only these action classes (names, e.g. \"Handshake\"); [] = all");
  const std::vector<std::string>& known = interx_actions();
  for (const std::string& a : o.actions) {
    if (std::find(known.begin(), known.end(), a) == known.end()) r.fail("actions", "unknown action class '" + a + "'" + did_you_mean(a, known));
  }
  return o;
}

nlohmann::json InterXOptions::to_json() const {
  return {{"root", root}, {"source_fps", source_fps}, {"target_fps", target_fps}, {"min_frames", min_frames},
          {"max_frames", max_frames}, {"on_problem", on_problem}, {"cache", use_cache}, {"cache_dir", cache_dir},
          {"splits", splits}, {"actions", actions}};
}

int64_t ProblemCounts::total() const {
  int64_t n = 0;
  for (const auto& [k, v] : counts) n += v;
  return n;
}

void ProblemCounts::add(const std::string& kind, const std::string& example) {
  ++counts[kind];
  if (examples.size() < 10) examples.push_back(example);
}

const std::vector<std::string>& interx_actions() {
  static const std::vector<std::string> actions = [] {
    const fs::path file = motion::data_dir() / "interx_actions.json";
    const nlohmann::json doc = read_json_file(file);
    std::vector<std::string> a = doc.at("actions").get<std::vector<std::string>>();
    if (a.size() != 40) throw DataError("expected 40 actions in " + file.string());
    return a;
  }();
  return actions;
}

int64_t parse_action(const std::string& id) {
  // GgggTtttAaaaRrrr: four letters G, T, A, R each followed by 3 digits.
  if (id.size() != 16) return -1;
  const char letters[] = {'G', 'T', 'A', 'R'};
  for (int k = 0; k < 4; ++k) {
    if (id[static_cast<size_t>(4 * k)] != letters[k]) return -1;
    for (int d = 1; d <= 3; ++d) {
      if (!std::isdigit(static_cast<unsigned char>(id[static_cast<size_t>(4 * k + d)]))) return -1;
    }
  }
  return std::stoll(id.substr(9, 3));
}

MotionSequence load_interx_sequence(const fs::path& root, const std::string& id, const InterXOptions& options,
                                    size_t action_count) {
  MotionSequence seq;
  seq.id = id;
  const fs::path dir = root / "motions" / id;
  seq.action = parse_action(id);
  if (seq.action < 0 || seq.action >= static_cast<int64_t>(action_count)) {
    throw SequenceProblem("bad_id", "id '" + id + "' is not GgggTtttAaaaRrrr with an action index below " +
                                        std::to_string(action_count), (root / "splits").string());
  }
  at::Tensor aa1, aa2, t1, t2;
  read_person(dir / "P1.npz", &aa1, &t1);
  read_person(dir / "P2.npz", &aa2, &t2);
  if (aa1.size(0) != aa2.size(0)) {
    throw SequenceProblem("length_mismatch", "P1 has " + std::to_string(aa1.size(0)) + " frames, P2 " +
                                                 std::to_string(aa2.size(0)), dir.string());
  }
  if (!at::isfinite(aa1).all().item<bool>() || !at::isfinite(aa2).all().item<bool>() ||
      !at::isfinite(t1).all().item<bool>() || !at::isfinite(t2).all().item<bool>()) {
    throw SequenceProblem("non_finite", "NaN or infinite values", dir.string());
  }
  const fs::path text_file = root / "texts" / (id + ".txt");
  std::error_code ec;
  if (!fs::exists(text_file, ec)) throw SequenceProblem("missing_text", "no text file", text_file.string());
  seq.texts = read_lines(text_file);
  if (seq.texts.empty()) throw SequenceProblem("missing_text", "text file has no description", text_file.string());
  for (size_t i = 0; i < seq.texts.size(); ++i) {
    if (!is_valid_utf8(seq.texts[i])) {
      throw SequenceProblem("bad_text", "description " + std::to_string(i + 1) + " is not valid UTF-8", text_file.string());
    }
  }

  seq.source_frames = aa1.size(0);
  const int64_t step = options.source_fps / options.target_fps;
  at::Tensor aa = at::stack({aa1, aa2}, 1).slice(0, 0, seq.source_frames, step);   // [T, 2, 52, 3]
  at::Tensor trans = at::stack({t1, t2}, 1).slice(0, 0, seq.source_frames, step);  // [T, 2, 3]
  const int64_t T = aa.size(0);
  if (T < options.min_frames) return seq;  // excluded; motion stays undefined
  if (T > options.max_frames) {
    aa = aa.narrow(0, 0, options.max_frames);
    trans = trans.narrow(0, 0, options.max_frames);
  }
  const at::Tensor r6 = motion::axis_angle_to_rot6d(aa);  // [T, 2, 52, 6]
  at::Tensor x = motion::assemble(trans, r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
  // Floor and horizontal origin from the neutral skeleton's FK.
  const at::Tensor joints = motion::forward_kinematics(x).positions;  // [T, 2, 55, 3]
  const float floor = joints.select(-1, 1).min().item<float>();
  const at::Tensor pelvis0 = joints[0][0][0];
  seq.world_offset = at::stack({pelvis0[0], at::full({}, floor), pelvis0[2]}).to(at::kFloat);
  x.narrow(-1, motion::kTranslationOffset, 3).sub_(seq.world_offset);
  seq.motion = x.contiguous();
  return seq;
}

namespace {

void check_interx_layout(const fs::path& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw IoError("dataset folder not found", root.string());
  for (const char* sub : {"motions", "texts", "splits"}) {
    if (!fs::is_directory(root / sub, ec)) {
      DataError e(std::string("not an Inter-X dataset: no ") + sub + "/ folder");
      e.set_file(root.string());
      throw e;
    }
  }
}

// The ids of a split's list, kept to `options.actions` when given, and the name of its cache file
// (a subset has its own, so it does not evict the whole split's).
std::pair<std::vector<std::string>, std::string> split_ids(const InterXOptions& options, const std::vector<std::string>& actions,
                                                           const std::string& name) {
  const fs::path split_file = fs::path(options.root) / "splits" / (name + ".txt");
  std::error_code ec;
  if (!fs::exists(split_file, ec)) {
    DataError e("split '" + name + "' has no list");
    e.set_file(split_file.string());
    throw e;
  }
  std::vector<std::string> ids = read_lines(split_file);
  std::string cache_name = name;
  if (!options.actions.empty()) {
    // Keep the ids of the chosen classes (ids that do not parse stay: the load reports them).
    std::set<int64_t> keep;
    for (const std::string& a : options.actions) keep.insert(std::find(actions.begin(), actions.end(), a) - actions.begin());
    ids.erase(std::remove_if(ids.begin(), ids.end(), [&](const std::string& id) {
                const int64_t a = parse_action(id);
                return a >= 0 && keep.count(a) == 0;
              }), ids.end());
    cache_name += "-" + std::to_string(fnv1a(nlohmann::json(options.actions).dump()) % 1000000007ULL);
  }
  return {ids, cache_name};
}

// Reads and preprocesses the sequences of `ids` in parallel (TBB, progress bar); problems stop
// the load or are counted, as options.on_problem says.
DatasetSplit load_split_files(const InterXOptions& options, const std::string& name, const std::vector<std::string>& ids, size_t actions) {
  DatasetSplit split;
  split.name = name;
  std::vector<MotionSequence> loaded(ids.size());
  std::vector<std::unique_ptr<SequenceProblem>> problems(ids.size());
  ProgressBar bar("load " + name, static_cast<int64_t>(ids.size()), {30.0, "seq"});
  std::atomic<bool> failed{false};
  const fs::path root = options.root;
  interact2ar::parallel_for(tbb::blocked_range<size_t>(0, ids.size(), 8), [&](const tbb::blocked_range<size_t>& range) {
    ScopedTorchThreads one(1);  // TBB supplies the parallelism; torch ops stay on this thread
    for (size_t i = range.begin(); i != range.end(); ++i) {
      if (failed && options.on_problem == "error") return;
      try {
        loaded[i] = load_interx_sequence(root, ids[i], options, actions);
      } catch (const SequenceProblem& p) {
        problems[i] = std::make_unique<SequenceProblem>(p);
        failed = true;
      }
      bar.advance();
    }
  });
  bar.finish();
  for (size_t i = 0; i < ids.size(); ++i) {
    if (problems[i]) {
      if (options.on_problem == "error") throw *problems[i];
      split.problems.add(problems[i]->kind(), ids[i] + ": " + problems[i]->what());
      continue;
    }
    if (!loaded[i].motion.defined()) {
      if (!loaded[i].id.empty()) ++split.excluded_short;
      continue;
    }
    if (loaded[i].source_frames / (options.source_fps / options.target_fps) > options.max_frames) ++split.cropped;
    split.sequences.push_back(std::move(loaded[i]));
  }
  if (split.problems.total() > 0) {
    log_warn("data: ", name, ": skipped ", split.problems.total(), " broken sequence(s); first: ", split.problems.examples.front());
  }
  return split;
}

// Per-feature mean and std over every frame and person of `sequences` (sums in double, sequence
// by sequence: no copy of the whole split).
std::pair<at::Tensor, at::Tensor> feature_statistics(const std::vector<MotionSequence>& sequences) {
  at::Tensor sum = at::zeros({motion::kFeatures}, at::kDouble), sum_sq = at::zeros({motion::kFeatures}, at::kDouble);
  int64_t count = 0;
  for (const MotionSequence& s : sequences) {
    const at::Tensor f = s.motion.reshape({-1, motion::kFeatures}).to(at::kDouble);
    sum += f.sum(0);
    sum_sq += f.square().sum(0);
    count += f.size(0);
  }
  const at::Tensor mean = sum / static_cast<double>(count);
  const at::Tensor var = (sum_sq / static_cast<double>(count) - mean.square()).clamp_min(0) *
                         (static_cast<double>(count) / static_cast<double>(std::max<int64_t>(count - 1, 1)));
  // Constant features (jaw-free rest parts) stay finite.
  return {mean.to(at::kFloat), var.sqrt().clamp_min(1e-4).to(at::kFloat)};
}

// The statistics of the train split (or the first split loaded): from stats.npz when every split
// came from the cache, else computed and written there.
void attach_statistics(InterXDataset& ds, const fs::path& cache_dir, bool all_cached) {
  const std::string stats_split = ds.splits.count("train") ? "train" : ds.splits.begin()->first;
  const std::vector<MotionSequence>& train = ds.splits[stats_split].sequences;
  if (train.empty()) {
    DataError e("split '" + stats_split + "' has no usable sequences");
    e.set_file(ds.options.root);
    throw e;
  }
  const fs::path stats_file = cache_dir / "stats.npz";
  std::error_code ec;
  if (all_cached && fs::exists(stats_file, ec)) {
    try {
      const io::NpzArchive stats = io::read_npz(stats_file);
      ds.mean = io::npz_tensor(stats, "mean", stats_file, {motion::kFeatures});
      ds.std = io::npz_tensor(stats, "std", stats_file, {motion::kFeatures});
      return;
    } catch (const Error& e) {
      log_warn("data: unreadable statistics (", e.what(), "); recomputing");
    }
  }
  std::tie(ds.mean, ds.std) = feature_statistics(train);
  if (!ds.options.use_cache) return;
  try {
    io::write_npz(stats_file, {{"mean", io::NpyArray::from_tensor(ds.mean)}, {"std", io::NpyArray::from_tensor(ds.std)},
                               {"split", io::NpyArray::from_strings({stats_split}, {})}});
  } catch (const Error& e) {
    log_warn("data: cannot write statistics (", e.what(), ")");
  }
}

}  // namespace

InterXDataset load_interx(const InterXOptions& options) {
  InterXDataset ds;
  ds.options = options;
  ds.actions = interx_actions();
  check_interx_layout(options.root);
  const fs::path cache_dir = options.cache_dir.empty() ? fs::path(default_cache_dir(options.root)) : fs::path(options.cache_dir);
  bool all_cached = options.use_cache;
  std::error_code ec;
  for (const std::string& name : options.splits) {
    const auto [ids, cache_name] = split_ids(options, ds.actions, name);
    const uint64_t key = cache_key(options, name, ids);
    const fs::path cache_file = cache_dir / (cache_name + ".cache");
    if (options.use_cache && fs::exists(cache_file, ec)) {
      DatasetSplit cached;
      cached.name = name;
      const std::shared_ptr<MappedFile> mapped = map_file(cache_file);
      if (mapped && deserialize_split(mapped, key, ds.actions.size(), &cached)) {
        log_debug("data: ", name, " from cache ", cache_file.string());
        ds.splits[name] = std::move(cached);
        continue;
      }
      log_info("data: cache for ", name, " is stale, rebuilding");
    }
    all_cached = false;
    DatasetSplit split = load_split_files(options, name, ids, ds.actions.size());
    if (options.use_cache) {
      try {
        write_split_cache(cache_file, split, key);
      } catch (const IoError& e) {
        log_warn("data: cannot write cache (", e.what(), "); continuing without");
      }
    }
    ds.splits[name] = std::move(split);
  }
  ds.from_cache = all_cached;
  attach_statistics(ds, cache_dir, all_cached);
  return ds;
}

PersonParameters person_parameters(const at::Tensor& motion_tp, int64_t person) {
  const at::Tensor x = motion_tp.select(1, person).to(at::kFloat);  // [T, 315]
  PersonParameters p;
  p.trans = motion::translation(x).contiguous();
  p.root_orient = motion::rot6d_to_axis_angle(motion::root_6d(x)).contiguous();
  p.pose_body = motion::rot6d_to_axis_angle(motion::body_6d(x)).contiguous();
  const at::Tensor hands = motion::rot6d_to_axis_angle(motion::hands_6d(x));
  p.pose_lhand = hands.narrow(1, 0, 15).contiguous();
  p.pose_rhand = hands.narrow(1, 15, 15).contiguous();
  return p;
}

void write_person_npz(const fs::path& file, const PersonParameters& p, double fps, bool amass_extras, bool compress, int level) {
  io::NpzArchive a;
  a["root_orient"] = io::NpyArray::from_tensor(p.root_orient.to(at::kFloat).contiguous());
  a["pose_body"] = io::NpyArray::from_tensor(p.pose_body.to(at::kFloat).contiguous());
  a["pose_lhand"] = io::NpyArray::from_tensor(p.pose_lhand.to(at::kFloat).contiguous());
  a["pose_rhand"] = io::NpyArray::from_tensor(p.pose_rhand.to(at::kFloat).contiguous());
  a["trans"] = io::NpyArray::from_tensor(p.trans.to(at::kFloat).contiguous());
  a["betas"] = io::NpyArray::from_tensor(at::zeros({10}, at::kFloat));
  a["gender"] = io::NpyArray::from_strings({"neutral"}, {});
  if (amass_extras) {
    // AMASS/SMPL-X order: root, body 21, jaw, left eye, right eye, left hand 15, right hand 15.
    const int64_t T = p.trans.size(0);
    const at::Tensor face = at::zeros({T, 3, 3}, at::kFloat);
    a["poses"] = io::NpyArray::from_tensor(
        at::cat({p.root_orient.unsqueeze(1), p.pose_body, face, p.pose_lhand, p.pose_rhand}, 1).reshape({T, 165}).to(at::kFloat).contiguous());
    a["mocap_frame_rate"] = io::NpyArray::from_tensor(at::full({}, fps, at::kDouble));
    a["surface_model_type"] = io::NpyArray::from_strings({"smplx"}, {});
  }
  io::write_npz(file, a, compress, level);
}

void write_texts(const fs::path& root, const std::string& id, const std::vector<std::string>& texts) {
  std::string content;
  for (const std::string& t : texts) content += t + "\n";
  write_file_atomic(root / "texts" / (id + ".txt"), content);
}

void write_split(const fs::path& root, const std::string& split, const std::vector<std::string>& ids) {
  std::string content;
  for (const std::string& id : ids) content += id + "\n";
  write_file_atomic(root / "splits" / (split + ".txt"), content);
}

at::Tensor random_crop(const MotionSequence& s, int64_t frames, at::Generator& gen, int64_t* start) {
  const int64_t T = s.motion.size(0);
  int64_t begin = 0;
  if (T > frames) {
    begin = at::randint(0, T - frames + 1, {1}, gen, at::TensorOptions().dtype(at::kLong)).item<int64_t>();
  }
  if (start) *start = begin;
  return s.motion.narrow(0, begin, std::min(frames, T));
}

int64_t crop_start_holding(int64_t frame, int64_t length, int64_t frames, int64_t margin, at::Generator& gen) {
  if (frame < 0 || frame >= length || margin < 0 || 2 * margin >= frames) {
    throw DataError("crop_start_holding: needs 0 <= frame < length and 0 <= 2 * margin < frames (frame " + std::to_string(frame) +
                    ", length " + std::to_string(length) + ", frames " + std::to_string(frames) + ", margin " + std::to_string(margin) + ")");
  }
  if (length <= frames) return 0;
  const int64_t lo = std::max<int64_t>(0, frame - frames + 1 + margin), hi = std::min(frame - margin, length - frames);
  if (hi < lo) return std::clamp<int64_t>(frame - (frames - 1) / 2, 0, length - frames);
  return lo + at::randint(0, hi - lo + 1, {1}, gen, at::TensorOptions().dtype(at::kLong)).item<int64_t>();
}

PaddedCrops padded_crops(const std::vector<const MotionSequence*>& sequences, int64_t frames, at::Generator* generator) {
  const auto N = static_cast<int64_t>(sequences.size());
  const int64_t P = sequences.empty() ? kInterXPersons : sequences.front()->motion.size(1);
  PaddedCrops out{at::zeros({N, frames, P, motion::kFeatures}), at::zeros({N, frames}, at::kBool)};
  for (int64_t i = 0; i < N; ++i) {
    const MotionSequence& s = *sequences[static_cast<size_t>(i)];
    if (s.motion.size(1) != P) throw DataError("padded_crops: sequence " + s.id + " has " + std::to_string(s.motion.size(1)) + " people, the first " + std::to_string(P));
    const at::Tensor crop = generator ? random_crop(s, frames, *generator) : s.motion.narrow(0, 0, std::min(frames, s.motion.size(0)));
    out.motion[i].narrow(0, 0, crop.size(0)).copy_(crop);
    out.valid[i].narrow(0, 0, crop.size(0)).fill_(true);
  }
  return out;
}

PaddedCrops in_first_ground_frame(const PaddedCrops& crops) {
  const at::Tensor keep = crops.valid.unsqueeze(-1).unsqueeze(-1).to(crops.motion.scalar_type());
  return {motion::in_first_ground_frame(crops.motion) * keep, crops.valid};
}

}  // namespace interact2ar::data

// `stream`'s stdin: arbitrary bytes split into command lines (over-long ones dropped), each
// applied to a running schedule as the stream applies it between windows. Checks what must hold
// whatever the client sends: the schedule never grows past kMaxStreamFrames nor shrinks below
// the frames already generated, and no segment is empty.
#include <cstdlib>

#include "fuzz_util.h"
#include "stream_io.h"

using namespace interact2ar;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::write_seed("seed-0", "{\"prompt\": \"two people hug\"}\n{\"frames\": 300}\n");
  fuzz::write_seed("seed-1", "{\"disturbance\": {\"person\": 1, \"dx\": 0.5, \"dz\": 0, \"yaw_deg\": 30}}\n{\"stop\": true}\n");
  fuzz::write_seed("seed-2", "{\"frames\": 90, \"prompt\": \"wave\"}\nnot json\n{\"unknown\": 1}\n");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  cli::CommandLines lines(-1);
  // Fed in two reads, so a line split across reads is exercised too.
  const size_t cut = size / 2;
  std::vector<cli::CommandLines::Line> all = lines.feed(reinterpret_cast<const char*>(data), cut, false);
  for (auto& l : lines.feed(reinterpret_cast<const char*>(data) + cut, size - cut, true)) all.push_back(std::move(l));
  std::vector<PromptSegment> schedule = {{"two people shake hands", 120}};
  std::vector<DisturbanceEvent> events;
  bool stop = false;
  int64_t start = 0;
  for (const cli::CommandLines::Line& line : all) {
    if (line.dropped_bytes == 0 && line.text.size() > cli::kMaxCommandBytes) std::abort();
    fuzz::expect_clean_outcome([&] { cli::apply_stream_command(line.text, start, 2, schedule, events, stop); });
    const int64_t total = cli::schedule_frames(schedule);
    if (total > cli::kMaxStreamFrames || (total < start && !schedule.empty())) std::abort();
    for (const PromptSegment& s : schedule) {
      if (s.frames <= 0 || s.text.empty()) std::abort();
    }
    start = std::min<int64_t>(total, start + 30);  // a window was generated
  }
  return 0;
}

#include "sections.h"

#include "interact2ar/threads.h"

namespace interact2ar {

data::InterXOptions read_data_section(OptionReader& experiment, const std::string& doc, const std::string& default_root) {
  nlohmann::json data_json = experiment.raw("data", nlohmann::json::object(), doc);
  if (!default_root.empty() && data_json.is_object() && !data_json.contains("root")) data_json["root"] = default_root;
  OptionReader d(data_json, "/data", "data");
  data::InterXOptions data = data::InterXOptions::read(d);
  d.finish();
  experiment.set_resolved("data", d.resolved());
  return data;
}

int64_t read_threads(OptionReader& r) {
  int64_t threads = r.get<int64_t>("threads", 0,
                                   "torch threads of the training outside the shards (0: --threads, all cores by default); the model depends on it",
                                   Bounds::in_range(0, 1024));
  if (threads == 0) threads = configured_threads();
  r.set_resolved("threads", threads);
  return threads;
}

}  // namespace interact2ar

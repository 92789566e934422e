#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/training/distributed.h"

namespace interact2ar {

namespace fs = std::filesystem;

Job::~Job() = default;

// Defined in jobs/*.cc.
JobSpec memory_report_job_spec();
JobSpec train_job_spec();
JobSpec quickstart_job_spec();
JobSpec train_evaluator_job_spec();
JobSpec evaluate_job_spec();

const std::vector<JobSpec>& job_specs() {
  static const std::vector<JobSpec> specs = {memory_report_job_spec(), train_job_spec(), quickstart_job_spec(), train_evaluator_job_spec(),
                                             evaluate_job_spec()};
  return specs;
}

namespace {

struct Header {
  std::string name;
  uint64_t seed = 0;
  std::string output_dir;
  const JobSpec* job = nullptr;
};

// The keys every experiment has, whatever its job.
Header read_header(OptionReader& r, const std::string& default_name) {
  Header h;
  h.name = r.get<std::string>("name", default_name, "experiment name (default: the file name)");
  (void)r.get<std::string>("description", "", "free text, copied into the results");
  h.seed = static_cast<uint64_t>(r.require<int64_t>(
      "seed", "experiment seed; every component derives its own from it", Bounds::at_least(0)));
  if (r.has("world_size")) r.fail("world_size", "is recorded beside the outputs, not set: the launcher's WORLD_SIZE decides it");
  h.output_dir = r.get<std::string>("output_dir", "runs/" + h.name,
                                    "results folder, relative to the working directory");
  std::vector<std::string> names;
  for (const JobSpec& s : job_specs()) names.push_back(s.name);
  const std::string job = r.choice("job", names.front(), names, "what the experiment runs");
  for (const JobSpec& s : job_specs()) {
    if (s.name == job) h.job = &s;
  }
  return h;
}

std::string csv_cell(const nlohmann::json& v) {
  std::string text = v.is_string() ? v.get<std::string>() : v.dump();
  if (text.find_first_of(",\"\n") != std::string::npos) {
    std::string quoted = "\"";
    for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  }
  return text;
}

std::string md_cell(const nlohmann::json& v) {
  std::string text = v.is_string() ? v.get<std::string>() : v.dump();
  std::string out;
  for (char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

// Columns: `leading` first (run name, swept keys), then the jobs' columns in name order.
void write_summary_tables(const fs::path& dir, const std::vector<nlohmann::json>& rows,
                          std::vector<std::string> columns) {
  for (const nlohmann::json& row : rows) {
    for (auto it = row.begin(); it != row.end(); ++it) {
      if (it.value().is_structured()) continue;  // nested data is for summarize(), not tables
      if (std::find(columns.begin(), columns.end(), it.key()) == columns.end()) columns.push_back(it.key());
    }
  }
  std::ostringstream csv, md;
  for (size_t i = 0; i < columns.size(); ++i) {
    csv << (i ? "," : "") << csv_cell(columns[i]);
    md << "| " << columns[i] << " ";
  }
  csv << "\n";
  md << "|\n";
  for (size_t i = 0; i < columns.size(); ++i) md << "|---";
  md << "|\n";
  for (const nlohmann::json& row : rows) {
    for (size_t i = 0; i < columns.size(); ++i) {
      const nlohmann::json v = row.contains(columns[i]) ? row[columns[i]] : nlohmann::json("");
      csv << (i ? "," : "") << csv_cell(v);
      md << "| " << md_cell(v) << " ";
    }
    csv << "\n";
    md << "|\n";
  }
  write_file_atomic(dir / "summary.csv", csv.str());
  write_file_atomic(dir / "summary.md", md.str());
}

// A rank other than 0 runs every run's job beside rank 0 and writes nothing: no folder, lock,
// resolved configuration or summary.
ExperimentResult run_as_worker(ExperimentResult& result, const std::vector<Header>& headers, std::vector<std::unique_ptr<Job>>& jobs,
                               const PluginRegistry& registry, const ExperimentRunOptions& options) {
  const bool swept = result.runs.size() > 1 || !result.runs.front().sweep_values.empty();
  for (size_t i = 0; i < result.runs.size(); ++i) {
    RunContext context;
    context.name = result.runs[i].name;
    context.output_dir = swept ? result.output_dir / context.name : result.output_dir;
    context.seed = headers[i].seed;
    context.registry = &registry;
    context.resume = options.resume;
    context.group = options.group;
    context.writes_outputs = false;
    result.summaries.push_back(jobs[i]->run(context));
  }
  return result;
}

}  // namespace

ExperimentResult run_experiment(const fs::path& file, const PluginRegistry& registry,
                                const ExperimentRunOptions& options) {
  ExperimentResult result;
  nlohmann::json composed;
  std::vector<std::unique_ptr<Job>> jobs;
  std::vector<Header> headers;
  try {
    composed = compose_experiment(file, options.overrides);
    if (options.output_dir) composed["output_dir"] = *options.output_dir;
    const std::string default_name = file.stem().string();
    const std::string name = composed.contains("name") && composed["name"].is_string()
                                 ? composed["name"].get<std::string>()
                                 : default_name;
    result.runs = expand_sweep(composed, name);
    // Validate every run before the first one starts: a bad value in the last sweep point must
    // not surface after hours of work.
    for (ExperimentRun& run : result.runs) {
      OptionReader reader(run.config, "", "experiment");
      Header h = read_header(reader, default_name);
      std::unique_ptr<Job> job = h.job->create(reader, registry);
      reader.finish();
      run.config = reader.resolved();
      headers.push_back(h);
      jobs.push_back(std::move(job));
    }
  } catch (Error& e) {
    e.set_file(file.string());
    throw;
  }
  result.output_dir = headers.front().output_dir;
  const int64_t world_size = options.group ? options.group->world().size : 1;
  if (world_size > 1 && !headers.front().job->distributed) {
    ConfigError e("the job \"" + headers.front().job->name + "\" does not train data-parallel; run it as one process, not under launch (WORLD_SIZE=" +
                  std::to_string(world_size) + ")");
    e.set_file(file.string());
    e.set_pointer("/job");
    throw e;
  }
  if (options.dry_run) return result;
  if (options.group && options.group->world().rank != 0) return run_as_worker(result, headers, jobs, registry, options);

  const bool swept = result.runs.size() > 1 || !result.runs.front().sweep_values.empty();
  std::error_code ec;
  fs::create_directories(result.output_dir, ec);
  if (ec) throw IoError("cannot create folder: " + ec.message(), result.output_dir.string());
  // One job per output folder; with the folder held, temporaries in it are a killed job's.
  const FolderLock lock(result.output_dir);
  if (const int stale = remove_stale_temporaries(result.output_dir)) {
    log_info("experiment: removed ", stale, " temporary file(s) a stopped job left in ", result.output_dir.string());
  }
  write_json_atomic(result.output_dir / "experiment.json", composed);
  log_info("experiment ", result.runs.front().config.value("name", std::string()), ": ",
           result.runs.size(), " run(s), job ", headers.front().job->name, ", output ",
           result.output_dir.string());
  ProgressBar bar("runs", static_cast<int64_t>(result.runs.size()), {30.0, "run"});
  for (size_t i = 0; i < result.runs.size(); ++i) {
    const ExperimentRun& run = result.runs[i];
    RunContext context;
    context.name = run.name;
    context.output_dir = swept ? result.output_dir / run.name : result.output_dir;
    context.seed = headers[i].seed;
    context.registry = &registry;
    context.resume = options.resume;
    fs::create_directories(context.output_dir, ec);
    if (ec) throw IoError("cannot create folder: " + ec.message(), context.output_dir.string());
    context.group = options.group;
    nlohmann::json resolved = run.config;
    if (!run.sweep_values.empty()) resolved["sweep_values"] = run.sweep_values;
    if (headers[i].job->distributed) resolved["world_size"] = world_size;
    write_json_atomic(context.output_dir / "config.resolved.json", resolved);
    nlohmann::json row = jobs[i]->run(context);
    if (!row.is_object()) row = nlohmann::json::object();
    nlohmann::json full = {{"run", run.name}};
    for (auto it = run.sweep_values.begin(); it != run.sweep_values.end(); ++it) {
      full[it.key()] = it.value().is_structured() ? nlohmann::json(it.value().dump()) : it.value();
    }
    for (auto it = row.begin(); it != row.end(); ++it) full[it.key()] = it.value();
    result.summaries.push_back(std::move(full));
    bar.advance();
  }
  bar.finish();
  std::vector<std::string> leading = {"run"};
  for (auto it = result.runs.front().sweep_values.begin(); it != result.runs.front().sweep_values.end(); ++it) {
    leading.push_back(it.key());
  }
  write_summary_tables(result.output_dir, result.summaries, leading);
  if (headers.front().job->summarize) headers.front().job->summarize(result.output_dir, result.summaries);
  log_info("results: ", (result.output_dir / "summary.md").string());
  return result;
}

}  // namespace interact2ar

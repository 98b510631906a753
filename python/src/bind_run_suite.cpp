// Bindings of the study engine (r2r::study, include/r2r/study.hpp; docs/study.md): r2r.run_suite,
// r2r.merge_suite, r2r.Study and r2r.wins run a suite file or `r2r wins`' study (or one shard of it)
// and merge shards with the engine of `r2r study`, `r2r wins` and `r2r merge`, so their outputs are
// the CLI's byte for byte (tests/python/test_run_suite.py, test_study.py).
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/study.hpp"

namespace r2r::python {

namespace {

py::dict result_dict(const study::StudyResult& r) {
  py::dict d;
  d["out"] = r.out;
  d["shard"] = std::to_string(r.shard.index) + "/" + std::to_string(r.shard.count);
  d["runs"] = r.runs;
  d["total_jobs"] = r.total_jobs;
  d["figures"] = r.figures;
  d["wall_s"] = r.wall_s;
  return d;
}

/// What r2r.Study shows of a suite: its header, scenarios, rows and this shard's jobs (job order:
/// scenario, row, seed; io::Shard::owns).
py::dict suite_info(const io::Suite& s, const io::Shard& shard, std::optional<int> seeds) {
  py::dict d;
  d["name"] = s.name;
  d["title"] = s.title;
  d["layout"] = s.layout;
  d["seeds"] = seeds.value_or(s.seeds);
  py::list scenarios, rows, jobs;
  for (const auto& sc : s.scenarios) scenarios.append(sc.file.scenario.name);
  for (const auto& r : s.rows) {
    py::dict row;
    row["label"] = r.label;
    row["kind"] = r.kind;
    row["description"] = r.description;
    rows.append(row);
  }
  std::size_t index = 0;
  for (const auto& sc : s.scenarios)
    for (const auto& r : s.rows)
      for (const std::uint64_t seed : seed_range(seeds.value_or(s.seeds)))
        if (shard.owns(index++)) jobs.append(py::make_tuple(sc.file.scenario.name, r.label, seed));
  d["scenarios"] = scenarios;
  d["rows"] = rows;
  d["jobs"] = jobs;
  return d;
}

study::WinsOptions wins_options(const std::vector<std::string>& scenarios, const std::vector<std::string>& kinds, int seeds) {
  study::WinsOptions wo;
  wo.scenarios = scenarios;
  wo.kinds = kinds;
  wo.seeds = seeds;
  return wo;
}

}  // namespace

void bind_run_suite(py::module_& m) {
  m.def(
      "_run_suite",
      [](const std::string& suite, const std::string& out, const std::string& shard, std::optional<int> seeds, int workers,
         const std::string& plot_script, bool verbose) {
        study::StudyOptions so;
        so.shard = io::parse_shard(shard);
        so.out = out;
        so.seeds = seeds;
        so.workers = workers;
        so.no_plots = plot_script.empty();
        so.plot_script = plot_script;
        so.quiet = !verbose;
        study::StudyResult r;
        {
          py::gil_scoped_release release;  // the runs are C++ on the runner's threads
          r = study::run_suite(io::load_suite(suite), so);
        }
        return result_dict(r);
      },
      py::arg("suite"), py::arg("out"), py::arg("shard"), py::arg("seeds"), py::arg("workers"), py::arg("plot_script"),
      py::arg("verbose"), "r2r::study::run_suite (see r2r.run_suite)");
  m.def(
      "_merge_suite",
      [](const std::vector<std::string>& dirs, const std::string& out, const std::string& plot_script, bool verbose) {
        study::StudyResult r;
        {
          py::gil_scoped_release release;
          r = study::merge_studies(dirs, out, plot_script.empty(), plot_script, !verbose);
        }
        return result_dict(r);
      },
      py::arg("dirs"), py::arg("out"), py::arg("plot_script"), py::arg("verbose"),
      "r2r::study::merge_studies (see r2r.merge_suite)");
  m.def(
      "_suite_info",
      [](const std::string& suite, const std::string& shard, std::optional<int> seeds) {
        return suite_info(io::load_suite(suite), io::parse_shard(shard), seeds);
      },
      py::arg("suite"), py::arg("shard"), py::arg("seeds"), "io::load_suite: header, rows and this shard's jobs (r2r.Study)");
  m.def(
      "_wins_info",
      [](const std::vector<std::string>& scenarios, const std::vector<std::string>& kinds, int seeds,
         const std::string& shard) {
        return suite_info(study::wins_suite(wins_options(scenarios, kinds, seeds)), io::parse_shard(shard), std::nullopt);
      },
      py::arg("scenarios"), py::arg("kinds"), py::arg("seeds"), py::arg("shard"),
      "study::wins_suite: the suite `r2r wins` runs (r2r.Study.wins)");
  m.def(
      "_run_wins",
      [](const std::vector<std::string>& scenarios, const std::vector<std::string>& kinds, int seeds, const std::string& out,
         const std::string& shard, int workers, bool verbose) {
        study::WinsOptions wo = wins_options(scenarios, kinds, seeds);
        wo.out = out;
        wo.shard = io::parse_shard(shard);
        wo.workers = workers;
        wo.quiet = !verbose;
        study::StudyResult r;
        {
          py::gil_scoped_release release;
          r = study::run_wins(wo);
        }
        return result_dict(r);
      },
      py::arg("scenarios"), py::arg("kinds"), py::arg("seeds"), py::arg("out"), py::arg("shard"), py::arg("workers"),
      py::arg("verbose"), "r2r::study::run_wins (see r2r.wins)");
}

}  // namespace r2r::python

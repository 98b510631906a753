// Bindings of the study engine (r2r::study, include/r2r/study.hpp; docs/study.md): r2r.run_suite and
// r2r.merge_suite run a suite file (or one shard of it) and merge shards with the engine of
// `r2r study` and `r2r merge`, so their outputs are the CLI's byte for byte (tests/python/test_run_suite.py).
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "r2r/error.hpp"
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
}

}  // namespace r2r::python

// Bindings of the experiment runner (scenarios x controllers x seeds on a pool of threads, common
// random numbers): jobs whose controllers come from make_controller's factory or from a Python
// callable, results, groups and their aggregates (the same code as the C++ runner's summary).
#include "controllers.hpp"
#include "metrics_fields.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"

namespace r2r::python {

namespace {

/// A Python object shared by std::function copies on any thread; released under the GIL.
std::shared_ptr<py::object> share(py::object o) {
  return std::shared_ptr<py::object>(new py::object(std::move(o)), [](py::object* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
}

/// The controllers that the Python factories of one _run_experiment call returned (weak references,
/// used under the GIL): the same object returned twice, i.e. one instance shared by two jobs, is
/// refused whatever the worker count (a shared instance gives wrong trajectories in parallel).
struct ReturnedControllers {
  struct Entry {
    py::object ref;  ///< weakref.ref to the controller
    std::string who;
  };
  std::vector<Entry> entries;
  void check_and_add(const py::object& c, const std::string& label, std::uint64_t seed) {
    const py::module_ weakref = py::module_::import("weakref");
    std::vector<Entry> live;
    live.reserve(entries.size() + 1);
    for (Entry& e : entries) {
      const py::object target = e.ref();
      if (target.is_none()) continue;  // freed: its id may be reused, it is not the same object
      if (target.is(c))
        throw ConfigError("controller '" + label + "' (seed " + std::to_string(seed) +
                          "): the factory returned the same controller object as for " + e.who +
                          "; each job needs its own controller (one instance shared by jobs gives wrong "
                          "trajectories): create a new one in every call of the factory");
      live.push_back(std::move(e));
    }
    live.push_back(Entry{weakref.attr("ref")(c), "controller '" + label + "', seed " + std::to_string(seed)});
    entries = std::move(live);
  }
};

std::shared_ptr<ReturnedControllers> returned_registry() {
  return std::shared_ptr<ReturnedControllers>(new ReturnedControllers, [](ReturnedControllers* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
}

ControllerFactory factory_of(const PyScenario& s, const py::handle& spec, const std::string& label,
                             const std::shared_ptr<ReturnedControllers>& returned) {
  if (py::isinstance<py::tuple>(spec) && py::len(spec) == 2 && py::isinstance<py::str>(spec[py::int_(0)])) {
    const auto kind = spec[py::int_(0)].cast<std::string>();
    // The kind parsed once; validated once here (clear error before any thread starts), like the CLI.
    const io::ControllerKind k = io::parse_controller_kind(kind);
    const Settings st = settings_from(s.file, k, spec[py::int_(1)].cast<py::dict>());
    (void)io::make_controller(k, st.file);
    // The seeded factory of r2r study / wins (io::seeded_controller_factory): the run seed keys the
    // controller's sampling, as `r2r run --seed` does.
    return io::seeded_controller_factory(k, std::make_shared<const io::ScenarioFile>(st.file));
  }
  if (!PyCallable_Check(spec.ptr()))
    throw py::type_error("controller spec: must be (kind, overrides) or a callable seed -> r2r.Controller");
  auto fn = share(py::reinterpret_borrow<py::object>(spec));
  return ControllerFactory([fn, label, returned](std::uint64_t seed) -> std::unique_ptr<Controller> {
    py::gil_scoped_acquire gil;
    py::object c = (*fn)(seed);
    if (!py::isinstance<Controller>(c))
      throw py::type_error("controller factory: returned " + py::repr(c).cast<std::string>() +
                           ", must return an r2r.Controller");
    returned->check_and_add(c, label, seed);
    return std::make_unique<HeldController>(std::move(c));
  });
}

py::tuple job_state(const JobResult& r) {
  py::object tr = py::none();
  if (r.trajectory.steps() > 0) tr = py::cast(PyTrajectory{r.trajectory, true});
  return py::make_tuple(r.scenario, r.controller, r.seed, r.plant_seed, r.ok, r.error, tr, r.metrics, r.wall_time_s);
}

JobResult job_from(const py::tuple& t) {
  JobResult r;
  r.scenario = t[0].cast<std::string>();
  r.controller = t[1].cast<std::string>();
  r.seed = t[2].cast<std::uint64_t>();
  r.plant_seed = t[3].cast<std::uint64_t>();
  r.ok = t[4].cast<bool>();
  r.error = t[5].cast<std::string>();
  if (!t[6].is_none()) r.trajectory = t[6].cast<PyTrajectory>().tr;
  r.metrics = t[7].cast<RunMetrics>();
  r.wall_time_s = t[8].cast<double>();
  return r;
}

}  // namespace

void bind_experiment(py::module_& m) {
  py::class_<JobResult>(m, "JobResult",
                        "One run of the runner: scenario, controller (label), seed, plant_seed, ok, error, "
                        "trajectory (None if\nnot kept), metrics (RunMetrics), wall_time_s [s].")
      .def_readonly("scenario", &JobResult::scenario)
      .def_readonly("controller", &JobResult::controller)
      .def_readonly("seed", &JobResult::seed)
      .def_readonly("plant_seed", &JobResult::plant_seed)
      .def_readonly("ok", &JobResult::ok)
      .def_readonly("error", &JobResult::error)
      .def_readonly("metrics", &JobResult::metrics)
      .def_readonly("wall_time_s", &JobResult::wall_time_s)
      .def_property_readonly("trajectory", [](const JobResult& r) -> py::object {
        if (r.trajectory.steps() == 0) return py::none();
        return py::cast(PyTrajectory{r.trajectory, true});
      })
      .def("__repr__", [](const JobResult& r) {
        return "JobResult(" + r.scenario + " / " + r.controller + " / seed " + std::to_string(r.seed) +
               (r.ok ? ", ok" : ", failed: " + r.error) + ")";
      })
      .def(py::pickle(&job_state, &job_from));

  py::class_<ExperimentGroup>(m, "ExperimentGroup", "The runs of one scenario x controller and their aggregate.")
      .def_readonly("scenario", &ExperimentGroup::scenario)
      .def_readonly("controller", &ExperimentGroup::controller)
      .def_readonly("runs", &ExperimentGroup::runs, "indices into ExperimentResult.runs")
      .def_readonly("stats", &ExperimentGroup::stats)
      .def("__repr__", [](const ExperimentGroup& g) {
        return "ExperimentGroup(" + g.scenario + " / " + g.controller + ", " + std::to_string(g.runs.size()) + " runs)";
      });

  py::class_<ExperimentResult>(m, "ExperimentResult",
                               "Results in job order (runs), workers, wall_time_s; groups() aggregates per scenario x "
                               "controller\n(the C++ runner's summary).")
      .def_readonly("runs", &ExperimentResult::runs)
      .def_readonly("workers", &ExperimentResult::workers)
      .def_readonly("wall_time_s", &ExperimentResult::wall_time_s)
      .def("failed", &ExperimentResult::failed)
      .def("groups", &ExperimentResult::groups)
      .def(
          "find",
          [](const ExperimentResult& r, const std::string& sc, const std::string& c, std::uint64_t seed) -> py::object {
            const JobResult* j = r.find(sc, c, seed);
            if (!j) return py::none();
            return py::cast(*j);
          },
          py::arg("scenario"), py::arg("controller"), py::arg("seed"))
      .def_static(
          "from_runs",
          [](std::vector<JobResult> runs, int workers, double wall) {
            ExperimentResult r;
            r.runs = std::move(runs);
            r.workers = workers;
            r.wall_time_s = wall;
            return r;
          },
          py::arg("runs"), py::arg("workers") = 0, py::arg("wall_time_s") = 0.0,
          "from_runs(runs, workers=0, wall_time_s=0) -> ExperimentResult (e.g. runs gathered from Dask workers)")
      .def("__repr__", [](const ExperimentResult& r) {
        return "ExperimentResult(" + std::to_string(r.runs.size()) + " runs, " + std::to_string(r.failed()) +
               " failed, " + std::to_string(r.workers) + " workers, " + check_fmt(r.wall_time_s) + " s)";
      })
      .def(py::pickle(
          [](const ExperimentResult& r) { return py::make_tuple(r.runs, r.workers, r.wall_time_s); },
          [](const py::tuple& t) {
            ExperimentResult r;
            r.runs = t[0].cast<std::vector<JobResult>>();
            r.workers = t[1].cast<int>();
            r.wall_time_s = t[2].cast<double>();
            return r;
          }));

  m.def(
      "_run_experiment",
      [](const py::list& jobs_py, int workers, const MetricOptions& metrics, bool keep, bool stop_on_error,
         const py::object& progress) {
        std::vector<ExperimentJob> jobs;
        const auto returned = returned_registry();
        for (auto j : jobs_py) {
          const auto t = j.cast<py::tuple>();
          const auto& s = t[0].cast<const PyScenario&>();
          const auto label = t[1].cast<std::string>();
          jobs.push_back(ExperimentJob{s.file.scenario, label, factory_of(s, t[2], label, returned),
                                       t[3].cast<std::uint64_t>()});
        }
        ExperimentOptions o;
        o.workers = workers;
        o.metrics = metrics;
        o.keep_trajectories = keep;
        o.stop_on_error = stop_on_error;
        if (!progress.is_none()) {
          auto fn = share(progress);
          o.progress = [fn](const ExperimentProgress& p) {
            if (CallbackErrors::instance().any()) return;
            py::gil_scoped_acquire gil;
            try {
              (*fn)(p.done, p.total, p.elapsed_s, p.failed);
            } catch (py::error_already_set& e) {
              CallbackErrors::instance().record(std::string("progress callback: ") + e.what());
            }
          };
        }
        return without_gil([&] { return run_experiment(jobs, o); });
      },
      py::arg("jobs"), py::arg("workers"), py::arg("metrics"), py::arg("keep_trajectories"), py::arg("stop_on_error"),
      py::arg("progress"));
}

}  // namespace r2r::python

// Bindings of MPPI cost terms: the built-in terms, CostSpec, and Python-defined terms (a subclass of
// r2r.CostTerm whose evaluate(batch) gets the block's sampled states as zero-copy numpy views).
#include <cmath>

#include "common.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"

namespace r2r::python {

namespace {

/// What a Python cost term sees: views into the MPPI block's buffers, valid during evaluate() only.
struct PyCostBatch {
  const CostBatch* b = nullptr;
};

py::array fview_2d(const float* p, py::ssize_t rows, py::ssize_t cols, py::ssize_t stride, py::handle base) {
  const auto s = static_cast<py::ssize_t>(sizeof(float));
  py::array a(py::dtype::of<float>(), {rows, cols}, {stride * s, s}, p, base);
  make_read_only(a);
  return a;
}
py::object fview_1d(const float* p, py::ssize_t count, py::handle base) {
  if (p == nullptr) return py::none();
  py::array a(py::dtype::of<float>(), {count}, {static_cast<py::ssize_t>(sizeof(float))}, p, base);
  make_read_only(a);
  return a;
}

const CostBatch& batch_of(const py::object& self) {
  const auto& pb = self.cast<const PyCostBatch&>();
  if (pb.b == nullptr) raise(config_error, "CostBatch: used after evaluate() returned (its views are only valid during the call)");
  return *pb.b;
}

/// Trampoline: a CostTerm implemented in Python.
class PyCostTerm : public CostTerm {
 public:
  std::string name() const override {
    py::gil_scoped_acquire gil;
    py::handle self = py::detail::get_object_handle(static_cast<const CostTerm*>(this),
                                                     py::detail::get_type_info(typeid(CostTerm)));
    if (!self) return "python";
    py::object n = py::getattr(self, "name", py::none());
    if (PyCallable_Check(n.ptr())) n = n();
    if (py::isinstance<py::str>(n)) return n.cast<std::string>();
    return py::type::of(self).attr("__name__").cast<std::string>();
  }

  void evaluate(const CostBatch& b, float* out) const override {
    auto fill_zero = [&] { std::fill(out, out + b.count, 0.0f); };
    if (CallbackErrors::instance().any()) return fill_zero();  // a term already failed in this run
    py::gil_scoped_acquire gil;
    try {
      py::function f = py::get_override(static_cast<const CostTerm*>(this), "evaluate");
      if (!f) throw std::runtime_error("CostTerm subclass must define evaluate(self, batch)");
      py::object batch = py::cast(PyCostBatch{&b});
      py::object res;
      try {
        res = f(batch);
      } catch (...) {
        batch.cast<PyCostBatch&>().b = nullptr;
        throw;
      }
      batch.cast<PyCostBatch&>().b = nullptr;
      auto a = py::array_t<float, py::array::forcecast>::ensure(res);
      if (!a || a.ndim() != 1 || a.shape(0) != b.count)
        throw std::runtime_error("must return a 1-D array of batch.count = " + std::to_string(b.count) + " costs, got " +
                                 std::string(py::repr(res)).substr(0, 80));
      const float* p = a.data();
      for (int s = 0; s < b.count; ++s) {
        if (!std::isfinite(p[s]))
          throw std::runtime_error("returned a non-finite cost (" + check::fmt(p[s]) + ") for sample " + std::to_string(s));
        out[s] = p[s];
      }
    } catch (const std::exception& e) {
      CallbackErrors::instance().record("cost term '" + name() + "'.evaluate: " + e.what());
      fill_zero();
    }
  }
};

/// A shared_ptr to the term that keeps its Python object (and so a Python subclass's state) alive.
std::shared_ptr<const CostTerm> hold(const py::object& term) {
  if (!py::isinstance<CostTerm>(term)) throw py::type_error("CostSpec: term must be an r2r.CostTerm");
  auto* raw = term.cast<CostTerm*>();
  auto keep = std::make_shared<py::object>(term);
  return std::shared_ptr<const CostTerm>(raw, [keep](const CostTerm*) mutable {
    py::gil_scoped_acquire gil;
    *keep = py::object();
  });
}

py::object held_object(const std::shared_ptr<const CostTerm>& t) {
  // A Python subclass's term is still registered (hold() keeps it alive): pybind11 returns it.
  return py::cast(std::const_pointer_cast<CostTerm>(t));
}

std::string spec_repr(const CostSpec& c) {
  std::string s = "CostSpec(stage=[";
  for (std::size_t i = 0; i < c.stage.size(); ++i)
    s += (i ? ", " : "") + c.stage[i].term->name() + "*" + check::fmt(c.stage[i].weight);
  s += "], terminal=[";
  for (std::size_t i = 0; i < c.terminal.size(); ++i)
    s += (i ? ", " : "") + c.terminal[i].term->name() + "*" + check::fmt(c.terminal[i].weight);
  return s + "], terminal_weight=" + check::fmt(c.terminal_weight) + ")";
}

}  // namespace

void bind_cost(py::module_& m) {
  py::class_<PyCostBatch>(m, "CostBatch",
                          "One block of MPPI rollout states at one time step, as zero-copy float32 numpy views "
                          "(read-only,\nvalid only during CostTerm.evaluate): x (2N, count) [N, m/s], T (N, count), "
                          "v (N, count), x_ref (2N,),\ndu (N, count) applied perturbation [N m] or None at the "
                          "terminal state, u_nom (N,) or None, u_eq (N,).")
      .def_property_readonly("n", [](py::object s) { return batch_of(s).n; }, "spans N")
      .def_property_readonly("count", [](py::object s) { return batch_of(s).count; }, "samples in the block")
      .def_property_readonly("time_index", [](py::object s) { return batch_of(s).time_index; }, "i of x_{i|t}, 1..H")
      .def_property_readonly("terminal", [](py::object s) { return batch_of(s).terminal; }, "phi at x_H")
      .def_property_readonly("dt", [](py::object s) { return batch_of(s).dt; }, "[s] model step")
      .def_property_readonly("x", [](py::object s) { const auto& b = batch_of(s); return fview_2d(b.x, 2 * b.n, b.count, b.stride, s); })
      .def_property_readonly("T", [](py::object s) { const auto& b = batch_of(s); return fview_2d(b.x, b.n, b.count, b.stride, s); })
      .def_property_readonly("v", [](py::object s) { const auto& b = batch_of(s); return fview_2d(b.v(0), b.n, b.count, b.stride, s); })
      .def_property_readonly("x_ref", [](py::object s) { const auto& b = batch_of(s); return fview_1d(b.x_ref, 2 * b.n, s); })
      .def_property_readonly("T_ref", [](py::object s) { const auto& b = batch_of(s); return fview_1d(b.x_ref, b.n, s); })
      .def_property_readonly("du", [](py::object s) -> py::object {
        const auto& b = batch_of(s);
        if (b.du == nullptr) return py::none();
        return fview_2d(b.du, b.n, b.count, b.stride, s);
      })
      .def_property_readonly("u_nom", [](py::object s) { const auto& b = batch_of(s); return fview_1d(b.u_nom, b.n, s); })
      .def_property_readonly("u_eq", [](py::object s) { const auto& b = batch_of(s); return fview_1d(b.u_eq, b.n, s); });

  py::class_<CostTerm, PyCostTerm, std::shared_ptr<CostTerm>>(
      m, "CostTerm",
      "An MPPI state-cost term. Subclass it in Python and define evaluate(self, batch) -> (batch.count,) costs\n"
      "(unweighted; the weight comes from CostSpec.add). Called once per block of samples and time step,\n"
      "from the controller's threads with the GIL held. Errors are raised (CallbackError) after the run.")
      .def(py::init<>())
      .def_property_readonly("name", &CostTerm::name)
      .def(
          "reference_cost",
          [](const CostTerm& t, const py::handle& x, const py::handle& x_ref, int time_index, bool terminal, double dt) {
            const auto xs = py::len(x);
            if (xs % 2 != 0 || xs == 0) raise(config_error, "reference_cost: x must have 2N entries");
            const int n = static_cast<int>(xs / 2);
            const Eigen::VectorXd xv = vector_arg(x, 2 * n, "x"), rv = vector_arg(x_ref, 2 * n, "x_ref");
            const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
            return without_gil([&] {
              return t.evaluate_reference(n, xv.data(), rv.data(), terminal ? nullptr : zero.data(),
                                          terminal ? nullptr : zero.data(), zero.data(), time_index, terminal, dt);
            });
          },
          py::arg("x"), py::arg("x_ref"), py::arg("time_index") = 1, py::arg("terminal") = false, py::arg("dt") = 0.01,
          "reference_cost(x, x_ref, ...) -> float: the term's cost of one state (2N) against x_ref (2N), zero du.")
      .def("__repr__", [](const CostTerm& t) { return "<CostTerm " + t.name() + ">"; });

  py::class_<QuadraticTracking, CostTerm, std::shared_ptr<QuadraticTracking>>(
      m, "QuadraticTracking", "QuadraticTracking(q_diag): 14.A, sum_c Q_c (x_c - x_ref_c)^2 over the 2N channels.")
      .def(py::init([](const std::vector<double>& q) {
             return std::make_shared<QuadraticTracking>(Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<Eigen::Index>(q.size())));
           }),
           py::arg("q_diag"))
      .def_property_readonly("q", [](const QuadraticTracking& t) { return to_array(t.q()); });
  py::class_<L1Tension, CostTerm, std::shared_ptr<L1Tension>>(m, "L1Tension",
                                                              "L1Tension(): 14.B's L1 part, sum_i |T_i - T_ref_i| [N].")
      .def(py::init<>());
  py::class_<TensionBand, CostTerm, std::shared_ptr<TensionBand>>(
      m, "TensionBand", "TensionBand(band, count=False): sum_i max(0, |T_i - T_ref_i| - band) [N], or the count outside.")
      .def(py::init<double, bool>(), py::arg("band"), py::arg("count") = false);
  py::class_<TensionLimits, CostTerm, std::shared_ptr<TensionLimits>>(
      m, "TensionLimits", "TensionLimits(t_min, t_max): number of spans outside [t_min, t_max] [N] (indicator).")
      .def(py::init<double, double>(), py::arg("t_min"), py::arg("t_max"));

  py::class_<CostSpec>(m, "CostSpec",
                       "The MPPI state cost: stage entries (term, weight), terminal entries, terminal_weight.\n"
                       "CostSpec.quadratic(q) is 14.A, CostSpec.quadratic_l1(q, q_l1) is 14.B.")
      .def(py::init<>())
      .def_static("quadratic", [](const std::vector<double>& q) {
        return CostSpec::quadratic(Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<Eigen::Index>(q.size())));
      }, py::arg("q_diag"))
      .def_static("quadratic_l1", [](const std::vector<double>& q, double q_l1) {
        return CostSpec::quadratic_l1(Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<Eigen::Index>(q.size())), q_l1);
      }, py::arg("q_diag"), py::arg("q_l1"))
      .def(
          "add", [](CostSpec& c, const py::object& term, double w) -> CostSpec& { return c.add(hold(term), w); },
          py::arg("term"), py::arg("weight") = 1.0, py::return_value_policy::reference_internal,
          "add(term, weight=1.0) -> self: a stage term contributing weight * term(x).")
      .def(
          "add_terminal", [](CostSpec& c, const py::object& term, double w) -> CostSpec& { return c.add_terminal(hold(term), w); },
          py::arg("term"), py::arg("weight") = 1.0, py::return_value_policy::reference_internal)
      .def_readwrite("terminal_weight", &CostSpec::terminal_weight)
      .def_property_readonly("stage", [](const CostSpec& c) {
        py::list l;
        for (const auto& e : c.stage) l.append(py::make_tuple(held_object(e.term), e.weight));
        return l;
      }, "[(term, weight)]")
      .def_property_readonly("terminal", [](const CostSpec& c) {
        py::list l;
        for (const auto& e : c.terminal) l.append(py::make_tuple(held_object(e.term), e.weight));
        return l;
      })
      .def("validate", &CostSpec::validate, py::arg("n"))
      .def("__repr__", &spec_repr);

  m.def("bryson_q", [](int n, double t_max, double w_t, double v_max, double w_v) {
          return to_array(bryson_q(n, t_max, w_t, v_max, w_v));
        }, py::arg("n"), py::arg("t_max"),
        py::arg("w_t"), py::arg("v_max"), py::arg("w_v"),
        "bryson_q(n, t_max, w_t, v_max, w_v) -> Q diagonal (2N): w_t / t_max^2 [1/N^2] for tensions, w_v / v_max^2 "
        "[s^2/m^2] for speeds.");
}

}  // namespace r2r::python

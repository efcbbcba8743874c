// The one bindings file: exposes the engine to Python as utube._core.
// Users import utube; utube.Simulation wraps _core.Engine.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "simulation.hpp"

namespace py = pybind11;
using namespace utube;

namespace {

std::vector<double> flatten_xy(const py::array_t<double, py::array::forcecast>& a,
                               std::size_t n, const char* name) {
  if (a.ndim() != 2 || std::size_t(a.shape(0)) != n || a.shape(1) != 2)
    throw std::invalid_argument(std::string(name) + " must have shape (N, 2)");
  auto r = a.unchecked<2>();
  std::vector<double> out(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = r(i, 0);
    out[n + i] = r(i, 1);
  }
  return out;
}

std::vector<double> to_vector(const py::array_t<double, py::array::forcecast>& a) {
  auto r = a.unchecked<1>();
  std::vector<double> out(std::size_t(r.shape(0)));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = r(i);
  return out;
}

// (N, 2) view of a [x..., y...] buffer owned by the engine; `owner` keeps it alive.
py::array xy_view(double* data, std::size_t n, py::handle owner, bool writeable) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(n), py::ssize_t(2)},
              {py::ssize_t(sizeof(double)), py::ssize_t(n * sizeof(double))}, data, owner);
  if (!writeable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array vec_view(const double* data, std::size_t n, py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(n)}, {py::ssize_t(sizeof(double))}, data,
              owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::tuple container_arrays(const Container& c) {
  py::array_t<double> outline({py::ssize_t(c.outline.size()), py::ssize_t(2)});
  auto o = outline.mutable_unchecked<2>();
  for (std::size_t k = 0; k < c.outline.size(); ++k) {
    o(k, 0) = c.outline[k].x();
    o(k, 1) = c.outline[k].y();
  }
  py::array_t<double> segs({py::ssize_t(c.segments.size()), py::ssize_t(6)});
  auto s = segs.mutable_unchecked<2>();
  for (std::size_t k = 0; k < c.segments.size(); ++k) {
    const Segment& g = c.segments[k];
    const Vec2 b = g.a + g.length * g.t;
    s(k, 0) = g.a.x();
    s(k, 1) = g.a.y();
    s(k, 2) = b.x();
    s(k, 3) = b.y();
    s(k, 4) = g.n.x();
    s(k, 5) = g.n.y();
  }
  py::array_t<double> corners({py::ssize_t(c.corners.size()), py::ssize_t(2)});
  auto q = corners.mutable_unchecked<2>();
  for (std::size_t k = 0; k < c.corners.size(); ++k) {
    q(k, 0) = c.corners[k].x();
    q(k, 1) = c.corners[k].y();
  }
  return py::make_tuple(outline, segs, corners);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "utube engine (private; use the utube package)";
  m.attr("__version__") = UTUBE_VERSION;
  py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);

  py::class_<Container>(m, "Container")
      .def_static("box", &Container::box, py::arg("L_x"), py::arg("L_y"))
      .def_static("utube", &Container::utube, py::arg("L_x"), py::arg("L_y"), py::arg("d_t"),
                  py::arg("h_b"), py::arg("lid"))
      .def("arrays", &container_arrays,
           "(outline (M,2), segments (S,6) as ax, ay, bx, by, nx, ny, corners (C,2))")
      .def("inside", [](const Container& c, py::array_t<double, py::array::forcecast> p) {
             auto r = p.unchecked<2>();
             py::array_t<bool> out(r.shape(0));
             auto o = out.mutable_unchecked<1>();
             for (py::ssize_t i = 0; i < r.shape(0); ++i) o(i) = inside_outline(c, r(i, 0), r(i, 1));
             return out;
           })
      .def("clearance", [](const Container& c, py::array_t<double, py::array::forcecast> p) {
             auto r = p.unchecked<2>();
             py::array_t<double> out(r.shape(0));
             auto o = out.mutable_unchecked<1>();
             for (py::ssize_t i = 0; i < r.shape(0); ++i) o(i) = wall_clearance(c, r(i, 0), r(i, 1));
             return out;
           })
      .def_property_readonly("n_walls", &Container::n_walls);

  py::class_<Simulation>(m, "Engine")
      .def(py::init([](const Container& c, py::dict p, py::array_t<double, py::array::forcecast> pos,
                       py::array_t<double, py::array::forcecast> vel,
                       py::array_t<double, py::array::forcecast> radius,
                       py::array_t<double, py::array::forcecast> mass, int threads) {
             Config cfg;
             cfg.contact.k_n = p["k_n"].cast<double>();
             cfg.contact.gamma_n = p["gamma_n"].cast<double>();
             cfg.contact.gamma_s = p["gamma_s"].cast<double>();
             cfg.contact.mu = p["mu"].cast<double>();
             cfg.walls.model = WallModel(p["wall_model"].cast<int>());
             cfg.walls.e_w = p["e_w"].cast<double>();
             cfg.drive.g = p["g"].cast<double>();
             cfg.drive.amplitude = p["amplitude"].cast<double>();
             cfg.drive.omega = p["omega"].cast<double>();
             cfg.drive.enabled = p["drive"].cast<bool>();
             cfg.dt = p["dt"].cast<double>();
             cfg.skin = p["skin"].cast<double>();
             cfg.max_overlap = p["max_overlap"].cast<double>();
             cfg.dashpot = DashpotVelocity(p["dashpot"].cast<int>());
             cfg.precision = p.contains("precision") ? Precision(p["precision"].cast<int>())
                                                     : Precision::Double;
             cfg.seed = p["seed"].cast<std::uint64_t>();
             if (p.contains("specialise")) cfg.specialise = p["specialise"].cast<bool>();
             if (p.contains("arms") && !p["arms"].is_none()) {
               auto a = p["arms"].cast<std::vector<double>>();
               cfg.arms = {true, a.at(0), a.at(1), a.at(2), a.at(3), a.at(4)};
             }
             const std::vector<double> r = to_vector(radius);
             return new Simulation(c, cfg, flatten_xy(pos, r.size(), "positions"),
                                   flatten_xy(vel, r.size(), "velocities"), r, to_vector(mass),
                                   threads);
           }),
           py::arg("container"), py::arg("params"), py::arg("positions"), py::arg("velocities"),
           py::arg("radius"), py::arg("mass"), py::arg("threads") = 1)
      .def_property("threads", &Simulation::threads, &Simulation::set_threads,
                    "OpenMP threads of step(); any number gives the same bits")
      .def_property_readonly("monodisperse", &Simulation::monodisperse)
      .def_property_readonly("friction", &Simulation::friction)
      .def("memory_bytes", &Simulation::memory_bytes,
           "bytes held by the engine: state, neighbour list, buffers")
      .def("step", &Simulation::step, py::arg("n") = 1, py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("n", &Simulation::n)
      .def_property_readonly("t", &Simulation::time)
      .def_property_readonly("step_count", &Simulation::step_count)
      .def_property_readonly("step_origin", &Simulation::step_origin)
      .def("set_time_origin_here", &Simulation::set_time_origin_here)
      .def_property("drive_enabled", &Simulation::drive_enabled, &Simulation::set_drive_enabled)
      .def_property_readonly("positions", [](py::object self) {
        auto& s = self.cast<Simulation&>();
        return xy_view(s.pos(), s.n(), self, true);
      })
      .def_property_readonly("velocities", [](py::object self) {
        auto& s = self.cast<Simulation&>();
        return xy_view(s.vel(), s.n(), self, true);
      })
      .def_property_readonly("forces", [](py::object self) {
        auto& s = self.cast<Simulation&>();
        return xy_view(s.force(), s.n(), self, false);
      })
      .def_property_readonly("radius", [](py::object self) {
        auto& s = self.cast<Simulation&>();
        return vec_view(s.radius(), s.n(), self);
      })
      .def_property_readonly("mass", [](py::object self) {
        auto& s = self.cast<Simulation&>();
        return vec_view(s.mass(), s.n(), self);
      })
      .def_property_readonly("reference_positions", [](Simulation& s) {
        // Before the first step there is no list yet: the first step builds it from
        // the current positions, so those are its reference.
        const auto& ref = s.neighbours().ref;
        const double* r = ref.size() == 2 * s.n() ? ref.data() : s.pos();
        py::array_t<double> out({py::ssize_t(s.n()), py::ssize_t(2)});
        auto o = out.mutable_unchecked<2>();
        for (std::size_t i = 0; i < s.n(); ++i) {
          o(i, 0) = r[i];
          o(i, 1) = r[s.n() + i];
        }
        return out;
      })
      .def("restore",
           [](Simulation& s, py::array_t<double, py::array::forcecast> pos,
              py::array_t<double, py::array::forcecast> vel,
              py::array_t<double, py::array::forcecast> force,
              py::array_t<double, py::array::forcecast> ref, std::uint64_t step,
              std::uint64_t step0) {
             const std::size_t n = s.n();
             s.restore(flatten_xy(pos, n, "positions"), flatten_xy(vel, n, "velocities"),
                       flatten_xy(force, n, "forces"), flatten_xy(ref, n, "reference_positions"),
                       step, step0);
           })
      .def("kinetic_energy", &Simulation::kinetic_energy)
      .def("potential_energy", &Simulation::potential_energy)
      .def("contact_energy", &Simulation::contact_energy)
      .def("max_overlap", &Simulation::max_overlap)
      .def("peak_overlap", &Simulation::peak_overlap)
      .def("reset_peak_overlap", &Simulation::reset_peak_overlap)
      .def("height_difference", [](const Simulation& s) {
        const HeightDifference h = s.height_difference();
        return py::make_tuple(h.dy, h.n_left, h.n_right);
      })
      .def("contacts", [](const Simulation& s) {
        const auto c = s.contacts();
        py::array_t<std::uint32_t> out({py::ssize_t(c.size() / 2), py::ssize_t(2)});
        std::copy(c.begin(), c.end(), out.mutable_data());
        return out;
      })
      .def("wall_candidates", [](const Simulation& s) {
        const auto& c = s.wall_candidates();
        py::array_t<std::uint32_t> out({py::ssize_t(c.size()), py::ssize_t(2)});
        auto o = out.mutable_unchecked<2>();
        for (std::size_t k = 0; k < c.size(); ++k) {
          o(k, 0) = c.grain[k];
          o(k, 1) = c.wall[k];
        }
        return out;
      })
      .def_property_readonly("neighbour_builds", [](const Simulation& s) { return s.neighbours().builds; })
      .def_property_readonly("neighbour_pairs", [](const Simulation& s) { return s.neighbours().pairs; })
      .def_property_readonly("neighbour_slots", [](const Simulation& s) { return s.neighbours().out_j.size(); })
      .def_property_readonly("wall_collisions", [](const Simulation& s) { return s.wall_stats().collisions; })
      .def_property_readonly("wall_put_backs", [](const Simulation& s) { return s.wall_stats().put_backs; });

  m.attr("openmp") = openmp_available();
  m.attr("avx512") = bool(UTUBE_AVX512);
  m.def("rough_directions",
        [](std::uint64_t seed, std::uint64_t step, std::vector<std::uint32_t> grain,
           std::vector<std::uint32_t> wall) {
          if (grain.size() != wall.size())
            throw std::invalid_argument("grain and wall must have the same length");
          std::vector<double> c(grain.size()), s(grain.size());
          rough_directions(seed, step, grain.data(), wall.data(), grain.size(), c.data(), s.data());
          return py::make_tuple(py::array(py::cast(c)), py::array(py::cast(s)));
        },
        py::arg("seed"), py::arg("step"), py::arg("grain"), py::arg("wall"),
        "The rough walls' (cos theta, sin theta) as the engine draws them, W at a time (for tests).");
  m.def("cos_sin_pi", [](double u) {
        double c, s;
        cos_sin_pi(u, c, s);
        return py::make_tuple(c, s);
      }, py::arg("u"), "(cos(pi u), sin(pi u)) as the rough walls compute it (for tests).");
  m.def("philox_uniform", &Philox4x32::uniform, py::arg("seed"), py::arg("step"), py::arg("grain"),
        py::arg("wall"), "The wall-collision random stream (exposed for tests).");
}

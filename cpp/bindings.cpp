// The one bindings file: exposes the engine to Python as utube._core.
// Users import utube; utube.Simulation wraps _core.Engine.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <chrono>
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#include <cstdlib>

#include "engine.hpp"

// This file is compiled with the baseline flags: its engine is the scalar path (or,
// with UTUBE_NATIVE, the one path the build machine's flags give), and the others
// come from engine_avx2.cpp and engine_avx512.cpp when CMake builds them.
UTUBE_DEFINE_ENGINE_FACTORY

namespace utube {
#if UTUBE_HAVE_AVX2
EngineMaker make_engine_avx2;
#endif
#if UTUBE_HAVE_AVX512
EngineMaker make_engine_avx512;
#endif
}  // namespace utube

namespace py = pybind11;

#if UTUBE_PROFILING
// The profiling build's readings (profile.hpp): Engine.phase_cycles(),
// Engine.reset_phase_cycles(stride), and _core.tsc() / tsc_empty_interval().
void add_profile(py::module_& m) {
  using namespace utube;
  auto engine = py::reinterpret_borrow<py::class_<EngineApi>>(m.attr("Engine"));
  engine.def(
      "phase_cycles",
      [](const EngineApi& e) {
        const PhaseCycles& p = e.phase_cycles();
        const auto interval = [](const Interval& v) {
          py::dict d;
          d["sum"] = v.sum;
          d["n"] = v.n;
          d["dropped_sum"] = v.dropped_sum;
          d["dropped_n"] = v.dropped_n;
          return d;
        };
        py::dict coarse, fine, out;
        for (int k = 0; k < int(Prof::Count); ++k) coarse[kProfNames[k]] = interval(p.coarse[k]);
        for (int k = 0; k < int(Fine::Count); ++k) fine[kFineNames[k]] = interval(p.fine[k]);
        out["coarse"] = coarse;
        out["fine"] = fine;
        out["samples"] = p.samples;
        out["sampled_grains"] = p.sampled_grains;
        out["steps"] = p.steps;
        out["calls"] = p.calls;
        out["stride"] = p.stride;
        return out;
      },
      "TSC ticks by phase since the last reset (profiling build; profile.hpp)");
  engine.def(
      "reset_phase_cycles",
      [](EngineApi& e, std::uint64_t stride) { e.reset_phase_cycles(stride); },
      py::arg("stride") = 61, "zero the counters; sample one pack in `stride` (0: none)");
  m.def("tsc", [] { return tsc(); }, "the time-stamp counter now (profiling build)");
  m.def("tsc_empty_interval", &tsc_empty_interval,
        "TSC ticks between two fenced reads with nothing between (profiling build)");
  m.attr("profile") = true;
}
#endif
using namespace utube;

namespace {

std::vector<double> flatten_xy(const py::array_t<double, py::array::forcecast>& a, std::size_t n,
                               const char* name) {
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
  if (!writeable)
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// (ny, nx) read-only view of a row-major grid field owned by the engine.
py::array grid_view(const double* data, std::size_t nx, std::size_t ny, py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(ny), py::ssize_t(nx)},
              {py::ssize_t(nx * sizeof(double)), py::ssize_t(sizeof(double))}, data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array grid_copy(const std::vector<double>& v, std::size_t nx, std::size_t ny) {
  py::array_t<double> out({py::ssize_t(ny), py::ssize_t(nx)});
  std::copy(v.begin(), v.end(), out.mutable_data());
  return std::move(out);
}

const Gas& need_gas(const EngineApi& s) {
  if (!s.gas()) throw std::invalid_argument("this scene has no air (air.model = 'none')");
  return *s.gas();
}

// A (ny, nx) array of the gas grid as the engine's row-major cells.
std::vector<double> grid_values(const py::array_t<double, py::array::forcecast>& a, const Gas& g) {
  if (a.ndim() != 2 || std::size_t(a.shape(0)) != g.ny() || std::size_t(a.shape(1)) != g.nx())
    throw std::invalid_argument("air fields must have the gas grid's shape (ny, nx)");
  auto r = a.unchecked<2>();
  std::vector<double> v(g.nx() * g.ny());
  for (std::size_t j = 0; j < g.ny(); ++j)
    for (std::size_t i = 0; i < g.nx(); ++i) v[j * g.nx() + i] = r(j, i);
  return v;
}

py::array vec_view(const double* data, std::size_t n, py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(n)}, {py::ssize_t(sizeof(double))}, data,
              owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// ---- the vector paths: compiled into this extension, and run by this CPU ------------
struct SimdPath {
  const char* name;
  EngineFactory make;
  bool (*cpu_has)();
};

bool cpu_has_avx2() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}
bool cpu_has_avx512() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  return cpu_has_avx2() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
#else
  return false;
#endif
}
bool cpu_has_this_build() { return true; }  // bindings.cpp's own path runs here, or nothing would

// Best first. bindings.cpp's own path is always there.
const std::vector<SimdPath>& compiled_paths() {
  static const std::vector<SimdPath> paths = [] {
    std::vector<SimdPath> p;
#if UTUBE_HAVE_AVX512
    p.push_back({"avx512", &make_engine_avx512, &cpu_has_avx512});
#endif
#if UTUBE_HAVE_AVX2
    p.push_back({"avx2", &make_engine_avx2, &cpu_has_avx2});
#endif
    p.push_back({UTUBE_ARCH_NAME, &UTUBE_CAT(make_engine_, UTUBE_ARCH), &cpu_has_this_build});
    return p;
  }();
  return paths;
}

std::vector<std::string> simd_compiled() {
  std::vector<std::string> out;
  for (const SimdPath& p : compiled_paths()) out.push_back(p.name);
  return out;
}

std::vector<std::string> simd_available() {
  std::vector<std::string> out;
  for (const SimdPath& p : compiled_paths())
    if (p.cpu_has()) out.push_back(p.name);
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// An engine option as asked for: `name` if given, else $`env` if set (then `source`
// becomes the variable's name, for errors), else `fallback`.
std::string chosen(std::string name, std::string& source, const char* env, const char* fallback) {
  if (!name.empty()) return name;
  const char* v = std::getenv(env);
  if (!(v && *v)) return fallback;
  source = env;
  return v;
}

// The path an engine runs: `name`, else $UTUBE_SIMD if set, else the best this CPU
// runs. An unknown or unavailable path is an error naming the choices.
const SimdPath& find_path(std::string name, std::string source) {
  name = chosen(name, source, "UTUBE_SIMD", "");
  for (const SimdPath& p : compiled_paths()) {
    // None asked for: the first (best) path the CPU runs; the last one always runs.
    if (name.empty() ? !p.cpu_has() : name != p.name) continue;
    if (p.cpu_has()) return p;
    throw std::invalid_argument(source + "='" + name + "': this CPU lacks " + name +
                                " (it runs: " + join(simd_available()) + ")");
  }
  throw std::invalid_argument(source + "='" + name +
                              "' is not a vector path of this "
                              "build of utube (it has: " +
                              join(simd_compiled()) + "; this CPU runs: " + join(simd_available()) +
                              ")");
}

// The core's clock (GHz): a chain of dependent register-register adds, one cycle each
// on any x86 or Arm core, 8 per loop trip so that the loop's own instructions hide
// beside them; the best of five 0.02-0.05 s runs. (Adds of an immediate will not do:
// recent Intel cores fold chains of them at rename, several a cycle.) NaN where there
// is no such loop.
double clock_ghz() {
#if defined(__x86_64__) || defined(__aarch64__)
  double best = 0.0;
  for (int rep = 0; rep < 5; ++rep) {
    std::uint64_t x = 0, one = 1;
    const std::uint64_t trips = 10'000'000;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::uint64_t k = 0; k < trips; ++k) {
#if defined(__x86_64__)
      asm volatile(
          "add %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\t"
          "add %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\tadd %1, %0"
          : "+r"(x)
          : "r"(one));
#else
      asm volatile(
          "add %0, %0, %1\n\tadd %0, %0, %1\n\tadd %0, %0, %1\n\tadd %0, %0, %1\n\t"
          "add %0, %0, %1\n\tadd %0, %0, %1\n\tadd %0, %0, %1\n\tadd %0, %0, %1"
          : "+r"(x)
          : "r"(one));
#endif
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 8.0 * double(trips) / s * 1e-9);
  }
  return best;
#else
  return NAN;
#endif
}

// ---- partner loads: gathers, or grain records -----------------------------------------
// CPUs whose gathers are slow: Intel's Skylake-family cores (family 6, models 0x4E,
// 0x5E, 0x55 Skylake-SP/Cascade Lake, 0x8E, 0x9E, 0xA5, 0xA6) and AMD's Zen 1-4 (families
// 0x17, 0x19), whose gathers are microcoded; and Zen 5 (family 0x1A), whose gathers are
// not microcoded but still lose to the records there: on the window of issue 28 the
// avx512 path ran 1.4x faster with records (its in rows read each pair's force with one
// 128-bit load instead of two gathers; BENCHMARKS.md, "Issue 28: faster kernels"). On
// the one machine measured (Intel family 6 model 0xA7) gathers and records tie or
// gathers win (BENCHMARKS.md).
bool slow_gathers() {
#if defined(__x86_64__) || defined(__i386__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(0, &a, &b, &c, &d)) return false;
  const bool intel = b == 0x756e6547u && d == 0x49656e69u && c == 0x6c65746eu;  // GenuineIntel
  const bool amd = b == 0x68747541u && d == 0x69746e65u && c == 0x444d4163u;    // AuthenticAMD
  if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
  const unsigned base_family = (a >> 8) & 0xF, base_model = (a >> 4) & 0xF;
  const unsigned family = base_family == 0xF ? base_family + ((a >> 20) & 0xFF) : base_family;
  const unsigned model =
      (base_family == 6 || base_family == 0xF) ? (((a >> 16) & 0xF) << 4) | base_model : base_model;
  if (intel && family == 6)
    for (unsigned m : {0x4Eu, 0x5Eu, 0x55u, 0x8Eu, 0x9Eu, 0xA5u, 0xA6u})
      if (model == m) return true;
  return amd && (family == 0x17 || family == 0x19 || family == 0x1A);
#else
  return false;
#endif
}

// Whether an engine of `path` takes its partners from grain records: `name` if given,
// else $UTUBE_LOADS, else "auto" (records on avx2, and on avx512 for the CPUs above).
bool want_records(std::string name, const SimdPath& path) {
  std::string source = "partner_loads";
  name = chosen(name, source, "UTUBE_LOADS", "auto");
  const bool vector = std::string(path.name) != "scalar";
  if (name == "gather") return false;
  // avx2: records measured faster than its 4-lane gathers (BENCHMARKS.md); avx512:
  // gathers and records tie where gathers are fast, so records only where they are slow.
  if (name == "auto") return vector && (std::string(path.name) == "avx2" || slow_gathers());
  if (name == "records") {
    if (!vector)
      throw std::invalid_argument(source +
                                  "='records' needs a vector path (avx2, avx512); this engine "
                                  "runs 'scalar'");
    return true;
  }
  throw std::invalid_argument(source + "='" + name + "' is not one of 'auto', 'gather', 'records'");
}

// Whether an engine keeps its grains in cell order: `name` ('cells' or 'off') if
// given, else $UTUBE_SORT, else 'cells'.
bool want_sort(std::string name) {
  std::string source = "sort";
  name = chosen(name, source, "UTUBE_SORT", "cells");
  if (name == "cells") return true;
  if (name == "off") return false;
  throw std::invalid_argument(source + "='" + name + "' is not one of 'cells', 'off'");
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
      .def_static("box", &Container::box, py::arg("L_x"), py::arg("L_y"), py::arg("lid") = true,
                  "the rectangle [0, L_x] x [0, L_y], open at the top without `lid`")
      .def_static("utube", &Container::utube, py::arg("L_x"), py::arg("L_y"), py::arg("d_t"),
                  py::arg("h_b"), py::arg("lid"))
      .def_static("partitioned", &Container::partitioned, py::arg("L_x"), py::arg("L_y"),
                  py::arg("d_left"), py::arg("d_right"), py::arg("h_b"), py::arg("lid"),
                  "two chambers under one lid joined below a partition: a U-tube with "
                  "unequal arms or a partitioned box")
      .def_static("utube_round", &Container::utube_round, py::arg("L_x"), py::arg("L_y"),
                  py::arg("d_t"), py::arg("lid"), py::arg("sagitta"),
                  "U-tube with a round bend: polyline half circles within `sagitta` of the circle")
      .def_property_readonly("n_segments", [](const Container& c) { return c.segments.size(); })
      .def_property_readonly("n_corners", [](const Container& c) { return c.corners.size(); })
      .def("arrays", &container_arrays,
           "(outline (M,2), segments (S,6) as ax, ay, bx, by, nx, ny, corners (C,2))")
      .def("inside",
           [](const Container& c, py::array_t<double, py::array::forcecast> p) {
             auto r = p.unchecked<2>();
             py::array_t<bool> out(r.shape(0));
             auto o = out.mutable_unchecked<1>();
             for (py::ssize_t i = 0; i < r.shape(0); ++i)
               o(i) = inside_outline(c, r(i, 0), r(i, 1));
             return out;
           })
      .def("clearance",
           [](const Container& c, py::array_t<double, py::array::forcecast> p) {
             auto r = p.unchecked<2>();
             py::array_t<double> out(r.shape(0));
             auto o = out.mutable_unchecked<1>();
             for (py::ssize_t i = 0; i < r.shape(0); ++i)
               o(i) = wall_clearance(c, r(i, 0), r(i, 1));
             return out;
           })
      .def_property_readonly("n_walls", &Container::n_walls);

  // ---- the engine's configuration: named fields, enums, no defaults ---------------
  py::enum_<WallModel>(m, "WallModel")
      .value("rough", WallModel::Rough)
      .value("specular", WallModel::Specular)
      .value("soft", WallModel::Soft);
  py::enum_<WallFrame>(m, "WallFrame").value("tube", WallFrame::Tube).value("lab", WallFrame::Lab);
  py::enum_<WallTrigger>(m, "WallTrigger")
      .value("approach", WallTrigger::Approach)
      .value("contact", WallTrigger::Contact);
  py::enum_<DashpotMass>(m, "DashpotMass")
      .value("reduced", DashpotMass::Reduced)
      .value("grain", DashpotMass::Grain);
  py::enum_<DashpotVelocity>(m, "DashpotVelocity")
      .value("half_step", DashpotVelocity::HalfStep)
      .value("predicted", DashpotVelocity::Predicted);
  py::enum_<Precision>(m, "Precision")
      .value("double", Precision::Double)
      .value("mixed", Precision::Mixed);

  py::class_<ContactParams>(m, "ContactParams")
      .def(py::init([](double k_n, double gamma_n, double gamma_s, double mu, DashpotMass dm) {
             return ContactParams{k_n, gamma_n, gamma_s, mu, dm};
           }),
           py::kw_only(), py::arg("k_n"), py::arg("gamma_n"), py::arg("gamma_s"), py::arg("mu"),
           py::arg("dashpot_mass"))
      .def_readonly("k_n", &ContactParams::k_n)
      .def_readonly("gamma_n", &ContactParams::gamma_n)
      .def_readonly("gamma_s", &ContactParams::gamma_s)
      .def_readonly("mu", &ContactParams::mu)
      .def_readonly("dashpot_mass", &ContactParams::dashpot_mass);
  py::class_<WallParams>(m, "WallParams")
      .def(py::init([](WallModel model, double e_w, WallFrame frame, WallTrigger trigger,
                       double k_n, double gamma_s, double mu) {
             return WallParams{model, e_w, frame, trigger, k_n, gamma_s, mu};
           }),
           py::kw_only(), py::arg("model"), py::arg("e_w"), py::arg("frame"), py::arg("trigger"),
           py::arg("k_n"), py::arg("gamma_s"), py::arg("mu"))
      .def_readonly("model", &WallParams::model)
      .def_readonly("e_w", &WallParams::e_w)
      .def_readonly("frame", &WallParams::frame)
      .def_readonly("trigger", &WallParams::trigger)
      .def_readonly("k_n", &WallParams::k_n)
      .def_readonly("gamma_s", &WallParams::gamma_s)
      .def_readonly("mu", &WallParams::mu);
  py::enum_<Waveform>(m, "Waveform")
      .value("sine", Waveform::Sine)
      .value("triangular", Waveform::Triangle);
  py::class_<Drive>(m, "Drive")
      .def(py::init([](double g, double amplitude, double omega, bool enabled, Waveform waveform,
                       double tilt, double gravity_tilt) {
             return Drive{g, amplitude, omega, enabled, waveform, tilt, gravity_tilt};
           }),
           py::kw_only(), py::arg("g"), py::arg("amplitude"), py::arg("omega"), py::arg("enabled"),
           py::arg("waveform"), py::arg("tilt") = 0.0, py::arg("gravity_tilt") = 0.0)
      .def_readonly("g", &Drive::g)
      .def_readonly("amplitude", &Drive::amplitude)
      .def_readonly("omega", &Drive::omega)
      .def_readonly("enabled", &Drive::enabled)
      .def_readonly("waveform", &Drive::waveform)
      .def_readonly("tilt", &Drive::tilt)
      .def_readonly("gravity_tilt", &Drive::gravity_tilt)
      .def("peak_acceleration", &Drive::peak_acceleration)
      .def("g_eff", &Drive::g_eff, py::arg("t"))
      .def("g_eff_x", &Drive::g_eff_x, py::arg("t"))
      .def("tube_velocity", &Drive::tube_velocity, py::arg("t"));
  py::class_<Arms>(m, "Arms")
      .def(py::init([](double left_x0, double left_x1, double right_x0, double right_x1,
                       double y0) { return Arms{true, left_x0, left_x1, right_x0, right_x1, y0}; }),
           py::kw_only(), py::arg("left_x0"), py::arg("left_x1"), py::arg("right_x0"),
           py::arg("right_x1"), py::arg("y0"))
      .def_static(
          "none", [] { return Arms{false, 0, 0, 0, 0, 0}; }, "no arms (a box)")
      .def_readonly("defined", &Arms::defined)
      .def_readonly("left_x0", &Arms::left_x0)
      .def_readonly("left_x1", &Arms::left_x1)
      .def_readonly("right_x0", &Arms::right_x0)
      .def_readonly("right_x1", &Arms::right_x1)
      .def_readonly("y0", &Arms::y0);
  py::enum_<AirModel>(m, "AirModel").value("none", AirModel::None).value("darcy", AirModel::Darcy);
  py::enum_<AirCoupling>(m, "AirCoupling")
      .value("two_way", AirCoupling::TwoWay)
      .value("one_way", AirCoupling::OneWay);
  py::class_<AirParams>(m, "AirParams")
      .def(py::init([](AirModel model, AirCoupling coupling, double pressure_number,
                       double diffusion_number, double cell_size, std::uint32_t every) {
             return AirParams{model, coupling, pressure_number, diffusion_number, cell_size, every};
           }),
           py::kw_only(), py::arg("model"), py::arg("coupling"), py::arg("pressure_number"),
           py::arg("diffusion_number"), py::arg("cell_size"), py::arg("every"))
      .def_static(
          "none", [] { return AirParams{AirModel::None, AirCoupling::TwoWay, 0.0, 0.0, 0.0, 1}; },
          "no gas")
      .def_readonly("model", &AirParams::model)
      .def_readonly("coupling", &AirParams::coupling)
      .def_readonly("pressure_number", &AirParams::pressure_number)
      .def_readonly("diffusion_number", &AirParams::diffusion_number)
      .def_readonly("cell_size", &AirParams::cell_size)
      .def_readonly("every", &AirParams::every);
  py::class_<Config>(m, "Config")
      .def(
          py::init([](ContactParams contact, WallParams walls, Drive drive, Arms arms, double dt,
                      double skin, double max_overlap, DashpotVelocity dashpot, Precision precision,
                      bool specialise, std::uint64_t seed, bool rotation, AirParams air) {
            return Config{contact, walls,     drive,      arms, dt,       skin, max_overlap,
                          dashpot, precision, specialise, seed, rotation, air};
          }),
          py::kw_only(), py::arg("contact"), py::arg("walls"), py::arg("drive"), py::arg("arms"),
          py::arg("dt"), py::arg("skin"), py::arg("max_overlap"), py::arg("dashpot"),
          py::arg("precision"), py::arg("specialise"), py::arg("seed"), py::arg("rotation"),
          py::arg("air"))
      .def_readonly("contact", &Config::contact)
      .def_readonly("walls", &Config::walls)
      .def_readonly("drive", &Config::drive)
      .def_readonly("arms", &Config::arms)
      .def_readonly("dt", &Config::dt)
      .def_readonly("skin", &Config::skin)
      .def_readonly("max_overlap", &Config::max_overlap)
      .def_readonly("dashpot", &Config::dashpot)
      .def_readonly("precision", &Config::precision)
      .def_readonly("specialise", &Config::specialise)
      .def_readonly("seed", &Config::seed)
      .def_readonly("rotation", &Config::rotation)
      .def_readonly("air", &Config::air);

  py::class_<EngineApi>(m, "Engine")
      .def(py::init([](const Container& c, const Config& cfg,
                       py::array_t<double, py::array::forcecast> pos,
                       py::array_t<double, py::array::forcecast> vel,
                       py::array_t<double, py::array::forcecast> radius,
                       py::array_t<double, py::array::forcecast> mass, int threads,
                       const std::string& simd, const std::string& partner_loads,
                       const std::string& sort) {
             const SimdPath& path = find_path(simd, "simd");
             const bool records = want_records(partner_loads, path);
             const bool sorted = want_sort(sort);
             const std::vector<double> r = to_vector(radius);
             return path.make(c, cfg, flatten_xy(pos, r.size(), "positions"),
                              flatten_xy(vel, r.size(), "velocities"), r, to_vector(mass), threads,
                              records, sorted);
           }),
           py::arg("container"), py::arg("config"), py::arg("positions"), py::arg("velocities"),
           py::arg("radius"), py::arg("mass"), py::arg("threads") = 1, py::arg("simd") = "",
           py::arg("partner_loads") = "", py::arg("sort") = "",
           "simd: the vector path (simd_available()); empty: $UTUBE_SIMD, else the best. "
           "partner_loads: 'gather', 'records' or 'auto'; empty: $UTUBE_LOADS, else 'auto'. "
           "sort: 'cells' (grains stored in cell order, re-sorted at each neighbour-list "
           "build) or 'off'; empty: $UTUBE_SORT, else 'cells'")
      .def_property_readonly("simd", &EngineApi::simd, "the vector path this engine runs")
      .def_property_readonly(
          "partner_loads",
          [](const EngineApi& s) { return std::string(s.records() ? "records" : "gather"); },
          "how the pair kernel loads partners: 'gather' or 'records'")
      .def_property_readonly(
          "sort", [](const EngineApi& s) { return std::string(s.sorted() ? "cells" : "off"); },
          "how the engine stores its grains: 'cells' (in cell order) or 'off' (slot i = grain i)")
      .def_property_readonly(
          "slots",
          [](const EngineApi& s) {
            const auto v = s.slots();
            py::array_t<std::uint32_t> out(py::ssize_t(v.size()));
            std::copy(v.begin(), v.end(), out.mutable_data());
            return out;
          },
          "where the engine stores each grain now (slot of grain i), for tests")
      .def_property_readonly(
          "config", [](const EngineApi& s) { return s.config(); },
          "the configuration the engine runs with (a copy)")
      .def_property("threads", &EngineApi::threads, &EngineApi::set_threads,
                    "OpenMP threads of step(); any number gives the same bits")
      .def_property_readonly("monodisperse", &EngineApi::monodisperse)
      .def_property_readonly("friction", &EngineApi::friction)
      .def_property_readonly("soft_walls", &EngineApi::soft_walls)
      .def("memory_bytes", &EngineApi::memory_bytes,
           "bytes held by the engine: state, neighbour list, buffers")
      .def("step", &EngineApi::step, py::arg("n") = 1, py::call_guard<py::gil_scoped_release>())
      .def(
          "prepare", [](EngineApi& s) { s.step(0); },
          "forces and neighbour list of the current state, if it is new or was written to "
          "through the views (what the next step would do first)")
      .def_property_readonly("n", &EngineApi::n)
      .def_property_readonly("t", &EngineApi::time)
      .def_property_readonly("step_count", &EngineApi::step_count)
      .def_property_readonly("step_origin", &EngineApi::step_origin)
      .def("set_time_origin_here", &EngineApi::set_time_origin_here)
      .def_property("drive_enabled", &EngineApi::drive_enabled, &EngineApi::set_drive_enabled)
      .def_property_readonly("positions",
                             [](py::object self) {
                               auto& s = self.cast<EngineApi&>();
                               return xy_view(s.pos(), s.n(), self, true);
                             })
      .def_property_readonly("velocities",
                             [](py::object self) {
                               auto& s = self.cast<EngineApi&>();
                               return xy_view(s.vel(), s.n(), self, true);
                             })
      .def_property_readonly("forces",
                             [](py::object self) {
                               auto& s = self.cast<EngineApi&>();
                               return xy_view(s.force(), s.n(), self, false);
                             })
      .def_property_readonly("rotation", &EngineApi::rotation)
      .def_property_readonly(
          "angular_velocities",
          [](py::object self) -> py::object {
            auto& s = self.cast<EngineApi&>();
            if (!s.rotation()) return py::none();
            py::array a(py::dtype::of<double>(), {py::ssize_t(s.n())},
                        {py::ssize_t(sizeof(double))}, s.omega(), self);
            return std::move(a);
          },
          "(N,) spins (1/t0, counter-clockwise positive), writable; None without rotation")
      .def_property_readonly(
          "torques",
          [](py::object self) -> py::object {
            auto& s = self.cast<EngineApi&>();
            if (!s.rotation()) return py::none();
            return vec_view(s.torque(), s.n(), self);
          },
          "(N,) contact torques of the last step (m0 g d); None without rotation")
      .def_property_readonly("radius",
                             [](py::object self) {
                               auto& s = self.cast<EngineApi&>();
                               return vec_view(s.radius(), s.n(), self);
                             })
      .def_property_readonly("mass",
                             [](py::object self) {
                               auto& s = self.cast<EngineApi&>();
                               return vec_view(s.mass(), s.n(), self);
                             })
      .def_property_readonly("reference_positions",
                             [](EngineApi& s) {
                               // Before the first step there is no list yet: the first step builds
                               // it from the current positions, so those are its reference.
                               const std::vector<double> ref = s.reference_positions();
                               const double* r = ref.empty() ? s.pos() : ref.data();
                               py::array_t<double> out({py::ssize_t(s.n()), py::ssize_t(2)});
                               auto o = out.mutable_unchecked<2>();
                               for (std::size_t i = 0; i < s.n(); ++i) {
                                 o(i, 0) = r[i];
                                 o(i, 1) = r[s.n() + i];
                               }
                               return out;
                             })
      .def(
          "restore",
          [](EngineApi& s, py::array_t<double, py::array::forcecast> pos,
             py::array_t<double, py::array::forcecast> vel,
             py::array_t<double, py::array::forcecast> force,
             py::array_t<double, py::array::forcecast> ref, std::uint64_t step, std::uint64_t step0,
             py::object omega, py::object torque, py::object gas_force) {
            const std::size_t n = s.n();
            std::vector<double> w, t, g;
            if (!omega.is_none())
              w = to_vector(omega.cast<py::array_t<double, py::array::forcecast>>());
            if (!torque.is_none())
              t = to_vector(torque.cast<py::array_t<double, py::array::forcecast>>());
            if (!gas_force.is_none())
              g = flatten_xy(gas_force.cast<py::array_t<double, py::array::forcecast>>(), n,
                             "gas_force");
            s.restore(flatten_xy(pos, n, "positions"), flatten_xy(vel, n, "velocities"),
                      flatten_xy(force, n, "forces"), flatten_xy(ref, n, "reference_positions"),
                      step, step0, w, t, g);
          },
          py::arg("positions"), py::arg("velocities"), py::arg("forces"),
          py::arg("reference_positions"), py::arg("step"), py::arg("step_origin"),
          py::arg("omega") = py::none(), py::arg("torque") = py::none(),
          py::arg("gas_force") = py::none())
      .def_property_readonly(
          "air", [](const EngineApi& s) { return s.gas() != nullptr; },
          "whether the scene has a gas (air.model = 'darcy')")
      .def_property_readonly(
          "air_edges",
          [](const EngineApi& s) {
            const Gas& g = need_gas(s);
            return py::make_tuple(py::array(py::cast(g.edges_x())),
                                  py::array(py::cast(g.edges_y())));
          },
          "the gas grid's lines (x: nx + 1, y: ny + 1; d)")
      .def_property_readonly(
          "air_open_fraction",
          [](const EngineApi& s) {
            const Gas& g = need_gas(s);
            return grid_copy(g.open_fraction(), g.nx(), g.ny());
          },
          "(ny, nx) part of each cell inside the container (0: no gas there)")
      .def_property_readonly(
          "air_pressure",
          [](py::object self) {
            const Gas& g = need_gas(self.cast<const EngineApi&>());
            return grid_view(g.pressure(), g.nx(), g.ny(), self);
          },
          "(ny, nx) read-only view of p = P / P0 (NaN outside the gas)")
      .def(
          "air_set_pressure",
          [](EngineApi& s, py::array_t<double, py::array::forcecast> p) {
            need_gas(s);
            s.gas()->set_pressure(grid_values(p, *s.gas()));
          },
          py::arg("p"),
          "set p = P / P0 in the gas cells (finite, > 0); it acts from the next gas step")
      .def_property_readonly(
          "air_porosity",
          [](const EngineApi& s) -> py::object {
            const Gas& g = need_gas(s);
            if (g.porosity().empty()) return py::none();
            return grid_copy(g.porosity(), g.nx(), g.ny());
          },
          "(ny, nx) gas fraction of the last deposition (NaN outside the gas), None before it")
      .def_property_readonly(
          "air_force",
          [](py::object self) {
            auto& s = self.cast<EngineApi&>();
            need_gas(s);
            return xy_view(const_cast<double*>(s.gas_force()), s.n(), self, false);
          },
          "(N, 2) the gas's force on each grain (m0 g), held from the last gas step")
      .def_property_readonly(
          "air_step",
          [](const EngineApi& s) {
            need_gas(s);
            return s.gas_step();
          },
          "the step of the last gas step (or of the deposition a new state began with)")
      .def_property_readonly(
          "air_cells", [](const EngineApi& s) { return need_gas(s).n_fluid(); },
          "the gas cells (the unknowns of the pressure solve)")
      .def(
          "air_mass", [](const EngineApi& s) { return need_gas(s).mass(); },
          "the gas mass, sum eps p V over the cells (P0 d^3 / (R T))")
      .def(
          "air_restore",
          [](EngineApi& s, py::array_t<double, py::array::forcecast> p, py::object eps,
             std::uint64_t step) {
            const Gas& g = need_gas(s);
            std::vector<double> e;
            if (!eps.is_none())
              e = grid_values(eps.cast<py::array_t<double, py::array::forcecast>>(), g);
            s.restore_gas(grid_values(p, g), e, step);
          },
          py::arg("pressure"), py::arg("porosity"), py::arg("step"),
          "the gas's state from a checkpoint (with restore's gas_force)")
      .def("kinetic_energy", &EngineApi::kinetic_energy)
      .def("potential_energy", &EngineApi::potential_energy)
      .def("contact_energy", &EngineApi::contact_energy)
      .def("max_overlap", &EngineApi::max_overlap)
      .def("max_wall_overlap", &EngineApi::max_wall_overlap)
      .def("peak_overlap", &EngineApi::peak_overlap)
      .def("reset_peak_overlap", &EngineApi::reset_peak_overlap)
      .def("height_difference",
           [](const EngineApi& s) {
             const HeightDifference h = s.height_difference();
             return py::make_tuple(h.dy, h.n_left, h.n_right);
           })
      .def("contacts",
           [](const EngineApi& s) {
             const auto c = s.contacts();
             py::array_t<std::uint32_t> out({py::ssize_t(c.size() / 2), py::ssize_t(2)});
             std::copy(c.begin(), c.end(), out.mutable_data());
             return out;
           })
      .def(
          "contact_forces",
          [](const EngineApi& s) {
            const ContactForces c = s.contact_forces();
            const auto ids = [](const std::vector<std::uint32_t>& v) {
              py::array_t<std::uint32_t> a(py::ssize_t(v.size()));
              std::copy(v.begin(), v.end(), a.mutable_data());
              return a;
            };
            const auto vecs = [](const std::vector<double>& v) {
              py::array_t<double> a({py::ssize_t(v.size() / 2), py::ssize_t(2)});
              std::copy(v.begin(), v.end(), a.mutable_data());
              return a;
            };
            py::dict d;
            d["i"] = ids(c.i);
            d["j"] = ids(c.j);
            d["normal"] = vecs(c.normal);
            d["tangential"] = vecs(c.tangential);
            d["branch"] = vecs(c.branch);
            d["wall_grain"] = ids(c.wall_grain);
            d["wall"] = ids(c.wall);
            d["wall_normal"] = vecs(c.wall_normal);
            d["wall_tangential"] = vecs(c.wall_tangential);
            d["wall_branch"] = vecs(c.wall_branch);
            return d;
          },
          "the contacts now with their forces (eq. 1 at the current state; "
          "Simulation.contact_forces)")
      .def("wall_candidates",
           [](const EngineApi& s) {
             std::vector<std::uint32_t> grain, wall;
             s.wall_candidates(grain, wall);
             py::array_t<std::uint32_t> out({py::ssize_t(grain.size()), py::ssize_t(2)});
             auto o = out.mutable_unchecked<2>();
             for (std::size_t k = 0; k < grain.size(); ++k) {
               o(k, 0) = grain[k];
               o(k, 1) = wall[k];
             }
             return out;
           })
      .def_property_readonly("neighbour_builds", &EngineApi::neighbour_builds)
      .def_property_readonly("neighbour_pairs", &EngineApi::neighbour_pairs)
      .def_property_readonly("neighbour_slots", &EngineApi::neighbour_slots)
      .def_property_readonly("wall_collisions", &EngineApi::wall_collisions)
      .def_property_readonly("wall_put_backs", &EngineApi::wall_put_backs);
  UTUBE_PROF(add_profile(m);)

  m.def("air_permeability", &air_permeability, py::arg("s"),
        "the gas's permeability (d^2) at solid fraction s: Carman-Kozeny, capped at the "
        "Stokes limit d^2 / (18 s) (docs/model.md)");
  m.attr("openmp") = openmp_available();
  m.def("slow_gathers", &slow_gathers,
        "whether this CPU is one whose gathers are slow (partner_loads='auto' then picks "
        "records on avx512 too)");
  m.def("clock_ghz", &clock_ghz,
        "the core's clock now (GHz), from a chain of dependent adds (for benchmarks)");
  m.def("simd_compiled", &simd_compiled,
        "the vector paths compiled into this extension, best first");
  m.def("simd_available", &simd_available, "the compiled vector paths this CPU runs, best first");
  m.def(
      "simd_default", [] { return std::string(find_path("", "simd").name); },
      "the path an engine runs when none is asked for: $UTUBE_SIMD if set (an error if "
      "unknown or not run by this CPU), else the best available");
  m.def(
      "rough_directions",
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
  m.def(
      "cos_sin_pi",
      [](double u) {
        double c, s;
        cos_sin_pi(u, c, s);
        return py::make_tuple(c, s);
      },
      py::arg("u"), "(cos(pi u), sin(pi u)) as the rough walls compute it (for tests).");
  m.def("philox_uniform", &Philox4x32::uniform, py::arg("seed"), py::arg("step"), py::arg("grain"),
        py::arg("wall"), "The wall-collision random stream (exposed for tests).");
  m.def(
      "philox4x32_10",
      [](std::array<std::uint32_t, 4> counter, std::array<std::uint32_t, 2> key) {
        std::uint64_t c0 = counter[0], c1 = counter[1], c2 = counter[2], c3 = counter[3];
        Philox4x32::generate(c0, c1, c2, c3, std::uint64_t(key[0]) | std::uint64_t(key[1]) << 32);
        return py::make_tuple(std::uint32_t(c0), std::uint32_t(c1), std::uint32_t(c2),
                              std::uint32_t(c3));
      },
      py::arg("counter"), py::arg("key"),
      "Philox4x32-10 of a counter (4 words) and a key (2 words), as the engine computes it "
      "(for the Random123 known-answer tests).");
}

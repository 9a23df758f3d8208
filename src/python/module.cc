// `import heed` (issue #21): the pybind11 module `_heed` under the Python package python/heed.
// Plain functions over the pipeline: a drive's tables as numpy columns, an input analysed into a
// Part (picklable, so that Dask moves it between processes), a study classified from parts into
// the files `heed analyze` writes, the cascade fitted and applied on feature columns, a folder
// written all or nothing. Errors are `_heed.Error` (heed.Error) with heed's one-line message and
// its exit code in `.code`. The GIL is released while C++ works (a Dask worker keeps answering
// its scheduler meanwhile).
#include <dlfcn.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <exception>
#include <filesystem>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "heed/attention/cascade.h"
#include "heed/io/drive_folder.h"
#include "heed/io/model_json.h"
#include "heed/io/output_dir.h"
#include "heed/pipeline/pipeline.h"
#include "heed/ingest/image_head.h"
#include "heed/ingest/to_drive.h"
#include "src/python/part.h"

namespace py = pybind11;

namespace heed::python {
namespace pl = ::heed::pipeline;
namespace {

struct HeedError : std::exception {
  explicit HeedError(Status s) : status(std::move(s)) {}
  const char* what() const noexcept override { return status.message().c_str(); }
  Status status;
};

PyObject* g_error = nullptr;  // _heed.Error

[[noreturn]] void Throw(const Status& s) { throw HeedError(s); }
template <class T>
T Take(Result<T> r) {
  if (!r) Throw(r.status());
  return std::move(*r);
}

// Analysis options from a dict: the options of `heed analyze` by their flag names.
attention::AnalysisOptions OptionsFrom(const py::dict& d) {
  attention::AnalysisOptions o;
  for (const auto& [k, v] : d) {
    const std::string key = py::str(k);
    if (v.is_none()) continue;
    if (key == "method") {
      const std::string m = py::str(v);
      if (m != "paper" && m != "heed") {
        Throw(InvalidInput("options: method '" + m + "' is not paper or heed"));
      }
      o.method = m == "heed" ? attention::Method::kHeed : attention::Method::kPaper;
    } else if (key == "seed") {
      o.kmeans.seed = v.cast<uint64_t>();
    } else if (key == "evidence_threshold") {
      o.evidence.regular_threshold = v.cast<double>();
    } else if (key == "fv_half_deg") {
      o.gaze.fv_half_deg = v.cast<double>();
    } else if (key == "pv_outer_deg") {
      o.gaze.pv_outer_deg = v.cast<double>();
    } else if (key == "roi_ahead_m") {
      o.gaze.roi_ahead_m = v.cast<double>();
    } else if (key == "roi_side_m") {
      o.gaze.roi_side_m = v.cast<double>();
    } else if (key == "cyclists_separate") {
      o.gaze.cyclists_as_pedestrians = !v.cast<bool>();
    } else if (key == "detections") {
      o.keep_detections = v.cast<bool>();
    } else {
      Throw(InvalidInput("options: unknown option '" + key +
                         "' (method, seed, evidence_threshold, fv_half_deg, pv_outer_deg, "
                         "roi_ahead_m, roi_side_m, cyclists_separate, detections)"));
    }
  }
  if (const std::string e = o.Validate(); !e.empty()) Throw(InvalidInput("options: " + e));
  return o;
}

template <class T, class F>
py::array_t<T> Column(size_t n, F&& get) {
  py::array_t<T> a(static_cast<py::ssize_t>(n));
  auto m = a.template mutable_unchecked<1>();
  for (size_t i = 0; i < n; ++i) m(static_cast<py::ssize_t>(i)) = get(i);
  return a;
}

py::dict DriveTables(const Drive& d) {
  py::dict meta;
  meta["drive"] = d.meta.drive;
  meta["driver"] = d.meta.driver;
  meta["source"] = d.source;
  meta["eye_point_m"] = py::make_tuple(d.meta.eye_point_m.x, d.meta.eye_point_m.y);
  py::list laps;
  for (const auto& l : d.meta.laps) laps.append(py::make_tuple(l.lap, l.start, l.end));
  meta["laps"] = laps;
  meta["unknown_class_rows"] = d.unknown_class_rows;
  py::dict head, objects, ego;
  const auto& h = d.head;
  head["t"] = Column<double>(h.size(), [&](size_t i) { return h[i].t; });
  head["yaw_deg"] = Column<double>(h.size(), [&](size_t i) { return h[i].yaw_deg; });
  head["pitch_deg"] = Column<double>(h.size(), [&](size_t i) { return h[i].pitch_deg; });
  head["roll_deg"] = Column<double>(h.size(), [&](size_t i) { return h[i].roll_deg; });
  head["confidence"] = Column<double>(h.size(), [&](size_t i) { return h[i].confidence; });
  const auto& o = d.objects;
  objects["t"] = Column<double>(o.size(), [&](size_t i) { return o[i].t; });
  objects["id"] = Column<int64_t>(o.size(), [&](size_t i) { return o[i].id; });
  py::list cls;
  for (const auto& x : o) cls.append(ObjectClassName(x.cls));
  objects["class"] = cls;
  objects["x_m"] = Column<double>(o.size(), [&](size_t i) { return o[i].x_m; });
  objects["y_m"] = Column<double>(o.size(), [&](size_t i) { return o[i].y_m; });
  objects["width_m"] = Column<double>(o.size(), [&](size_t i) { return o[i].width_m; });
  objects["length_m"] = Column<double>(o.size(), [&](size_t i) { return o[i].length_m; });
  const auto& e = d.ego;
  ego["t"] = Column<double>(e.size(), [&](size_t i) { return e[i].t; });
  ego["x_m"] = Column<double>(e.size(), [&](size_t i) { return e[i].x_m; });
  ego["y_m"] = Column<double>(e.size(), [&](size_t i) { return e[i].y_m; });
  ego["heading_rad"] = Column<double>(e.size(), [&](size_t i) { return e[i].heading_rad; });
  ego["speed_mps"] = Column<double>(e.size(), [&](size_t i) { return e[i].speed_mps; });
  py::dict out;
  out["meta"] = meta;
  out["head"] = head;
  out["objects"] = objects;
  out["ego"] = ego;
  return out;
}

// The cascade's features from columns (NaN: an empty share).
std::vector<attention::CaseFeatures> FeaturesFrom(const py::dict& cols) {
  auto col = [&](const char* name) {
    if (!cols.contains(name))
      Throw(InvalidInput(std::string("features: no column '") + name + "'"));
    return py::array_t<double, py::array::c_style | py::array::forcecast>(cols[name]);
  };
  const auto nv = col("n_vehicle"), np = col("n_pedestrian"), fvv = col("fv_vehicle"),
             pvv = col("pv_vehicle"), fvp = col("fv_pedestrian"), pvp = col("pv_pedestrian"),
             share = col("vehicle_share"), cover = col("head_coverage");
  const py::ssize_t n = nv.size();
  for (const auto* a : {&np, &fvv, &pvv, &fvp, &pvp, &share, &cover}) {
    if (a->size() != n) Throw(InvalidInput("features: columns of different lengths"));
  }
  std::vector<attention::CaseFeatures> out(static_cast<size_t>(n));
  for (py::ssize_t i = 0; i < n; ++i) {
    auto& f = out[static_cast<size_t>(i)];
    const double v = nv.at(i), p = np.at(i);
    if (!(v >= 0) || !(p >= 0))
      Throw(InvalidInput("features: row " + std::to_string(i) +
                         ": n_vehicle and n_pedestrian must be >= 0"));
    f.n_vehicle = static_cast<size_t>(v);
    f.n_pedestrian = static_cast<size_t>(p);
    f.fv_vehicle = fvv.at(i);
    f.pv_vehicle = pvv.at(i);
    f.fv_pedestrian = fvp.at(i);
    f.pv_pedestrian = pvp.at(i);
    if (!std::isnan(share.at(i))) f.vehicle_share = share.at(i);
    if (!std::isnan(cover.at(i))) f.head_coverage = cover.at(i);
  }
  return out;
}

py::dict LabelColumns(const std::vector<attention::CaseLabels>& labels) {
  const size_t n = labels.size();
  py::dict out;
  out["eligible"] = Column<bool>(n, [&](size_t i) { return labels[i].eligible; });
  out["s_vehicle"] =
      Column<double>(n, [&](size_t i) { return labels[i].s_vehicle.value_or(kNaN); });
  out["s_pedestrian"] =
      Column<double>(n, [&](size_t i) { return labels[i].s_pedestrian.value_or(kNaN); });
  py::list scenario, attention;
  for (const auto& l : labels) {
    scenario.append(l.scenario);
    attention.append(l.attention);
  }
  out["scenario"] = scenario;
  out["attention"] = attention;
  return out;
}

// The head-pose stage for `head.images` (heed/recording/image_head.h) from the vision plugin:
// $HEED_VISION_PLUGIN, else libheed_vision.so in the folder above this module (BUILD/, where
// the heed binary has it beside itself). Loaded once for the life of the process.
Status LoadImageHead(std::string path) {
  if (ingest::GetImageHeadFactory() != nullptr) return {};
  if (path.empty()) {
    if (const char* env = std::getenv("HEED_VISION_PLUGIN"); env != nullptr && *env != '\0') {
      path = env;
    } else {
      Dl_info info{};
      if (dladdr(reinterpret_cast<void*>(&LoadImageHead), &info) == 0 ||
          info.dli_fname == nullptr) {
        return IoError("cannot find the module's own path to look for libheed_vision.so");
      }
      path =
          (std::filesystem::path(info.dli_fname).parent_path().parent_path() / "libheed_vision.so")
              .string();
    }
  }
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* e = dlerror();
    return IoError(path + ": cannot load the vision plugin (head pose from images): " +
                   (e ? e : "unknown error"));
  }
  using Get = ingest::ImageHeadFactory (*)();
  auto get = reinterpret_cast<Get>(dlsym(handle, "heed_image_head_factory"));
  if (get == nullptr) return IoError(path + ": has no head-pose stage for images");
  ingest::SetImageHeadFactory(get());
  return {};
}

// A classified study with the options it was classified with.
struct Study {
  pl::StudyResult result;
  attention::AnalysisOptions options;
};

}  // namespace
}  // namespace heed::python

using heed::python::HeedError;
using heed::python::Part;
namespace hp = heed::python;

PYBIND11_MODULE(_heed, m) {
  m.doc() = "heed's C++ core (issue #21); use the package `heed`.";
  hp::g_error = PyErr_NewException("_heed.Error", PyExc_Exception, nullptr);
  m.attr("Error") = py::handle(hp::g_error);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const HeedError& e) {
      py::object cls = py::reinterpret_borrow<py::object>(hp::g_error);
      py::object inst = cls(e.status.message());
      inst.attr("code") = static_cast<int>(e.status.code());
      PyErr_SetObject(hp::g_error, inst.ptr());
    }
  });
  m.attr("__version__") = HEED_VERSION;

  py::class_<hp::pl::StudyInputs>(m, "StudyInputs",
                                  "The topic map and sites a study's inputs share.")
      .def(py::init([](const std::string& topics, const std::string& sites,
                       const std::vector<std::string>& inputs) {
             hp::pl::InputOptions o;
             o.topics_path = topics;
             o.sites_path = sites;
             py::gil_scoped_release release;
             auto s = hp::Take(hp::pl::ReadStudyInputs(o, inputs));
             // Recordings whose head pose comes from camera images need the vision plugin.
             if (s.topics && !s.topics->head.images.empty()) {
               if (auto st = hp::LoadImageHead(""); !st.ok()) hp::Throw(st);
             }
             return s;
           }),
           py::arg("topics") = "", py::arg("sites") = "",
           py::arg("inputs") = std::vector<std::string>{})
      .def_property_readonly("topics",
                             [](const hp::pl::StudyInputs& s) { return s.options.topics_path; })
      .def_property_readonly("sites",
                             [](const hp::pl::StudyInputs& s) { return s.options.sites_path; })
      .def_property_readonly("site_names", [](const hp::pl::StudyInputs& s) {
        std::vector<std::string> names;
        for (const auto& x : s.sites) names.push_back(x.name);
        return names;
      });

  m.def(
      "load_image_head",
      [](const std::string& path) {
        py::gil_scoped_release release;
        if (auto st = hp::LoadImageHead(path); !st.ok()) hp::Throw(st);
        return heed::ingest::GetImageHeadFactory() != nullptr;
      },
      py::arg("path") = "",
      "Installs the head-pose stage of topic maps with head.images from libheed_vision.so "
      "(PATH, $HEED_VISION_PLUGIN, or BUILD/ above this module); done automatically when a "
      "study's topic map names head.images.");

  m.def(
      "is_recording", [](const std::string& path) { return hp::pl::IsRecordingInput(path); },
      py::arg("path"), "Whether PATH is a recording (.bag, .mcap, rosbag2 folder).");

  m.def(
      "open_drive",
      [](const std::string& path, const hp::pl::StudyInputs& study, const std::string& roles) {
        if (roles != "all" && roles != "named") {
          hp::Throw(heed::InvalidInput("roles: '" + roles + "' is not all or named"));
        }
        hp::pl::OpenedDrive d;
        {
          py::gil_scoped_release release;
          if (roles == "named" && hp::pl::IsRecordingInput(path)) {
            auto r = hp::Take(hp::pl::ReadRecordingInput(path, study, hp::pl::Roles::kNamed));
            d.drive = std::move(r.drive);
            d.warnings = std::move(r.warnings);
          } else {
            d = hp::Take(hp::pl::OpenDrive(path, study));
          }
        }
        py::dict out = hp::DriveTables(d.drive);
        out["warnings"] = d.warnings;
        return out;
      },
      py::arg("path"), py::arg("study"), py::arg("roles") = "all",
      "A drive folder or recording read whole: {'meta', 'head', 'objects', 'ego', 'warnings'}, "
      "the tables as dicts of numpy columns. roles='named': a recording's roles the topic map "
      "names (as `heed ingest`), not all three.");

  m.def(
      "drive_name",
      [](const std::string& path, const hp::pl::StudyInputs& study) {
        py::gil_scoped_release release;
        if (hp::pl::IsRecordingInput(path)) {
          if (!study.topics) {
            hp::Throw(heed::InvalidInput(
                path + ": a recording needs --topics FILE (the topic map, docs/method.md M10)"));
          }
          return hp::Take(heed::ingest::ReadRecordingMeta(path, study.topics->defaults)).drive;
        }
        return hp::Take(heed::io::ReadDriveMeta(path)).drive;
      },
      py::arg("path"), py::arg("study"),
      "The drive name an input gets (drive.yaml's 'drive', a recording's STEM.yaml, or the "
      "folder / file stem).");

  py::class_<Part>(m, "Part", "One input analysed: its cases, summary and warnings.")
      .def_property_readonly("path", [](const Part& p) { return p.path; })
      .def_property_readonly("drive", [](const Part& p) { return p.analysis.summary.drive; })
      .def_property_readonly("driver", [](const Part& p) { return p.analysis.summary.driver; })
      .def_property_readonly("n_cases", [](const Part& p) { return p.analysis.cases.size(); })
      .def_property_readonly("warnings", [](const Part& p) { return p.warnings; })
      .def_property_readonly("case_sites",
                             [](const Part& p) {
                               std::vector<std::string> s;
                               for (const auto& c : p.analysis.cases) s.push_back(c.c.site);
                               return s;
                             })
      .def("to_bytes", [](const Part& p) { return py::bytes(hp::PartToBytes(p)); })
      .def_static(
          "from_bytes",
          [](const py::bytes& b, const std::string& what) {
            std::string s = b;
            py::gil_scoped_release release;
            return hp::Take(hp::PartFromBytes(s, what));
          },
          py::arg("data"), py::arg("what") = "part")
      .def(py::pickle([](const Part& p) { return py::bytes(hp::PartToBytes(p)); },
                      [](const py::bytes& b) {
                        return hp::Take(hp::PartFromBytes(std::string(b), "pickled part"));
                      }));

  m.def(
      "analyze_input",
      [](const std::string& path, const hp::pl::StudyInputs& study, const py::dict& options) {
        const heed::attention::AnalysisOptions o = hp::OptionsFrom(options);
        py::gil_scoped_release release;
        auto a = hp::Take(hp::pl::AnalyzeInput(path, study, o));
        Part p;
        p.path = std::move(a.path);
        p.analysis = std::move(a.analysis);
        p.warnings = std::move(a.warnings);
        return p;
      },
      py::arg("path"), py::arg("study"), py::arg("options") = py::dict(),
      "One input -> its cases and metrics (docs/method.md M3-M7) as a Part.");

  py::class_<hp::Study>(m, "Study", "A study classified (M8).")
      .def_property_readonly("warnings", [](const hp::Study& s) { return s.result.warnings; })
      .def_property_readonly("fitted",
                             [](const hp::Study& s) { return s.result.classification.fitted; })
      .def_property_readonly("n_cases", [](const hp::Study& s) { return s.result.cases.size(); })
      .def(
          "files",
          [](const hp::Study& s, const std::vector<std::string>& inputs,
             const hp::pl::StudyInputs& study, const std::string& model_path) {
            std::vector<std::pair<std::string, std::string>> f;
            {
              py::gil_scoped_release release;
              f = hp::pl::AnalysisFiles(s.result, inputs, study.options, s.options, model_path);
            }
            py::list out;
            for (auto& [name, content] : f) out.append(py::make_tuple(name, py::bytes(content)));
            return out;
          },
          py::arg("inputs"), py::arg("study"), py::arg("model_path") = "",
          "The files `heed analyze` writes, as [(name, bytes)].");

  m.def(
      "classify",
      [](const std::vector<Part>& parts, const hp::pl::StudyInputs& study, const py::dict& options,
         const std::string& model_path) {
        hp::Study s;
        s.options = hp::OptionsFrom(options);
        py::gil_scoped_release release;
        std::optional<heed::attention::CascadeModel> model;
        if (!model_path.empty()) model = hp::Take(heed::io::ReadModelJson(model_path));
        std::vector<hp::pl::AnalyzedInput> inputs;
        inputs.reserve(parts.size());
        for (const Part& p : parts) {
          hp::pl::AnalyzedInput in;
          in.path = p.path;
          in.analysis = p.analysis;
          in.warnings = p.warnings;
          inputs.push_back(std::move(in));
        }
        s.result = hp::Take(
            hp::pl::ClassifyStudy(std::move(inputs), study, s.options, model ? &*model : nullptr));
        return s;
      },
      py::arg("parts"), py::arg("study"), py::arg("options") = py::dict(),
      py::arg("model_path") = "",
      "Parts (in input order) -> the study: drive names unique, the cascade fitted (or the "
      "model.json at MODEL_PATH applied).");

  m.def(
      "fit_cascade",
      [](const py::dict& features, const py::dict& options) {
        const auto o = hp::OptionsFrom(options);
        const auto f = hp::FeaturesFrom(features);
        py::gil_scoped_release release;
        auto model = hp::Take(heed::attention::FitCascade(f, o.eligibility, o.kmeans));
        size_t eligible = 0;
        for (const auto& x : f) eligible += heed::attention::IsEligible(x, o.eligibility) ? 1 : 0;
        return heed::io::ModelToJson(model, o, eligible);
      },
      py::arg("features"), py::arg("options") = py::dict(),
      "The paper's cascade (M8) fitted on feature columns; model.json's text.");

  m.def(
      "apply_cascade",
      [](const std::string& model_json, const py::dict& features, const py::dict& options) {
        const auto o = hp::OptionsFrom(options);
        const auto f = hp::FeaturesFrom(features);
        const auto model = hp::Take(heed::io::ModelFromJson(model_json, "model"));
        std::vector<heed::attention::CaseLabels> labels;
        {
          py::gil_scoped_release release;
          labels = heed::attention::ApplyCascade(model, f, o.eligibility);
        }
        return hp::LabelColumns(labels);
      },
      py::arg("model_json"), py::arg("features"), py::arg("options") = py::dict(),
      "Labels feature columns with a model.json's cascade.");

  m.def(
      "write_folder",
      [](const std::string& dir, const std::vector<std::pair<std::string, py::bytes>>& files,
         const std::set<std::string>& replaces, const std::vector<std::string>& protect) {
        std::vector<std::pair<std::string, std::string>> f;
        for (const auto& [name, b] : files) f.emplace_back(name, std::string(b));
        py::gil_scoped_release release;
        heed::io::StagedDir out(dir, replaces);
        heed::io::InputFiles inputs;
        for (const auto& p : protect) inputs.Add(p, true);
        out.Protect(std::move(inputs));
        if (auto st = out.CheckInputs(); !st.ok()) hp::Throw(st);
        for (const auto& [name, content] : f) {
          if (auto st = out.Add(name, content); !st.ok()) hp::Throw(st);
        }
        if (auto st = out.Commit(); !st.ok()) hp::Throw(st);
        return out.symlink_target();
      },
      py::arg("dir"), py::arg("files"), py::arg("replaces") = std::set<std::string>{},
      py::arg("protect") = std::vector<std::string>{},
      "DIR written all or nothing with FILES [(name, bytes)] (as `heed analyze` writes its "
      "folder); returns the symlink target written when DIR is a symlink, else ''.");
}

// nae-eval: score a bracketed exposure x gain sweep of one static scene with every metric
// (the noise-aware metric, its ablations and the baselines) and print which setting each
// selects; write the quality surfaces (CSV + PNG heat map per metric, optimum marked).
// The sweep is a directory named like the authors' dataset
// (Param-ISO-<gain dB>-ExpT-<exposure us>.jpg) or rendered by the simulator.
// Every metric goes through QualityMetric (MetricKind includes the baselines); the
// task-level ORB check on the selected frames is nae-task-eval.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"

namespace {

using namespace nae;

struct Options {
  std::string dir;    // dataset directory; empty: simulate
  std::string scene;  // simulator scene file; empty: procedural
  std::uint64_t seed = 1;
  int width = 320, height = 240;
  double brightness = 8.0;
  double illumination = 1.0;
  unsigned exposures = 21, gains = 13, seeds = 2;
  ControlLimits limits;
  std::string out;  // output prefix; empty: no files
  std::vector<std::string> metrics;
};

void usage(std::FILE* f) {
  std::fputs(
      "usage: nae-eval [options]\n"
      "  --dir DIR               sweep images Param-ISO-<gain dB>-ExpT-<exposure us>.(jpg|png)\n"
      "  --scene FILE            simulate a sweep of this photo/HDR file (default: procedural)\n"
      "  --seed N                procedural scene and noise seed (1)\n"
      "  --width N --height N    simulated frame size (320x240)\n"
      "  --brightness E          radiance of a white pixel, e-/us (8)\n"
      "  --illumination X        scene illumination factor (1; <1 = dim scene)\n"
      "  --exposures N --gains N --seeds N   simulated grid (21 x 13, 2 noise seeds)\n"
      "  --exposure-min US --exposure-max US --gain-min DB --gain-max DB  (100..33000, 0..24)\n"
      "  --metric A,B,...        metrics (default: all but entropy): noise-aware, gradient,\n"
      "                          gradient-entropy, entropy, noise-aware-robust, mean, shim2014,\n"
      "                          zhang2017, kim2018\n"
      "  --out PREFIX            write PREFIX-surface.csv and PREFIX-<metric>.png\n",
      f);
}

// One named metric (noise-aware kinds and baselines alike).
struct Metric {
  std::string name;
  std::unique_ptr<QualityMetric> qm;
};

struct Frame {
  ExposureGain value;
  std::vector<std::uint8_t> px;
  int w = 0, h = 0;
};

struct Cell {
  ExposureGain value;
  bool present = false;
  std::vector<double> score;  // per metric, mean over frames
  std::vector<bool> valid;    // per metric: every frame valid
  double mean = 0.0, noise = 0.0;
  unsigned frames = 0;
};

bool parse_double(const char* s, double& v) {
  char* end = nullptr;
  v = std::strtod(s, &end);
  return end && end != s && *end == '\0' && std::isfinite(v);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> v;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = s.find(',', a);
    const std::string t = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!t.empty()) v.push_back(t);
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return v;
}

// Grid axes and frames from a dataset directory.
bool load_dir(const std::string& dir, std::vector<double>& exps, std::vector<double>& gains,
              std::vector<Frame>& frames) {
  const std::regex re(
      R"(Param-ISO-([0-9]+(?:\.[0-9]+)?)-ExpT-([0-9]+(?:\.[0-9]+)?)\.(jpg|jpeg|png))",
      std::regex::icase);
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, m, re)) continue;
    cv::Mat img = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    if (img.empty()) {
      std::fprintf(stderr, "nae-eval: warning: cannot read %s, skipped\n", name.c_str());
      continue;
    }
    Frame f;
    f.value = {std::stod(m[2].str()), std::stod(m[1].str())};
    f.w = img.cols;
    f.h = img.rows;
    f.px.resize(static_cast<std::size_t>(f.w) * f.h);
    for (int y = 0; y < f.h; ++y)
      std::memcpy(&f.px[static_cast<std::size_t>(y) * f.w], img.ptr(y), f.w);
    exps.push_back(f.value.exposure_us);
    gains.push_back(f.value.gain_db);
    frames.push_back(std::move(f));
  }
  if (ec) {
    std::fprintf(stderr, "nae-eval: cannot list %s: %s\n", dir.c_str(), ec.message().c_str());
    return false;
  }
  auto uniq = [](std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  };
  uniq(exps);
  uniq(gains);
  if (frames.empty()) {
    std::fprintf(stderr, "nae-eval: no Param-ISO-<gain>-ExpT-<exposure>.jpg images in %s\n",
                 dir.c_str());
    return false;
  }
  return true;
}

void write_heatmap(const std::string& path, const std::string& name, const std::vector<Cell>& cells,
                   std::size_t mi, std::size_t ne, std::size_t ng, std::size_t best,
                   const std::vector<double>& exps, const std::vector<double>& gains) {
  double lo = 0.0, hi = 0.0;
  bool first = true;
  for (const Cell& c : cells)
    if (c.present && c.valid[mi]) {
      lo = first ? c.score[mi] : std::min(lo, c.score[mi]);
      hi = first ? c.score[mi] : std::max(hi, c.score[mi]);
      first = false;
    }
  const int cell = 16, left = 60, bottom = 40, top = 24;
  cv::Mat grey(static_cast<int>(ng) * cell, static_cast<int>(ne) * cell, CV_8UC1, cv::Scalar(0));
  cv::Mat invalid(grey.size(), CV_8UC1, cv::Scalar(0));
  for (std::size_t gi = 0; gi < ng; ++gi)
    for (std::size_t ei = 0; ei < ne; ++ei) {
      const Cell& c = cells[gi * ne + ei];
      const cv::Rect r(static_cast<int>(ei) * cell, static_cast<int>(ng - 1 - gi) * cell, cell,
                       cell);
      if (!c.present || !c.valid[mi]) {
        invalid(r).setTo(255);
        continue;
      }
      const double t = hi > lo ? (c.score[mi] - lo) / (hi - lo) : 1.0;
      grey(r).setTo(static_cast<int>(std::lround(255.0 * t)));
    }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_VIRIDIS);
  colour.setTo(cv::Scalar(60, 60, 60), invalid);  // invalid / missing: dark grey
  cv::Mat canvas(colour.rows + top + bottom, colour.cols + left + 10, CV_8UC3,
                 cv::Scalar(255, 255, 255));
  colour.copyTo(canvas(cv::Rect(left, top, colour.cols, colour.rows)));
  const std::size_t be = best % ne, bg = best / ne;
  const cv::Point centre(left + static_cast<int>(be) * cell + cell / 2,
                         top + static_cast<int>(ng - 1 - bg) * cell + cell / 2);
  cv::circle(canvas, centre, cell / 2 + 2, cv::Scalar(0, 0, 255), 2);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  char buf[128];
  std::snprintf(buf, sizeof buf, "%s: best %.1f dB, %.0f us", name.c_str(),
                cells[best].value.gain_db, cells[best].value.exposure_us);
  cv::putText(canvas, buf, {left, 16}, font, 0.4, cv::Scalar(0, 0, 0), 1);
  std::snprintf(buf, sizeof buf, "%.0f", gains.back());
  cv::putText(canvas, buf, {4, top + 12}, font, 0.35, cv::Scalar(0, 0, 0), 1);
  std::snprintf(buf, sizeof buf, "%.0f dB", gains.front());
  cv::putText(canvas, buf, {4, top + colour.rows - 2}, font, 0.35, cv::Scalar(0, 0, 0), 1);
  std::snprintf(buf, sizeof buf, "%.0f us", exps.front());
  cv::putText(canvas, buf, {left, top + colour.rows + 14}, font, 0.35, cv::Scalar(0, 0, 0), 1);
  std::snprintf(buf, sizeof buf, "%.0f us (log)", exps.back());
  cv::putText(canvas, buf, {left + colour.cols - 80, top + colour.rows + 14}, font, 0.35,
              cv::Scalar(0, 0, 0), 1);
  if (!cv::imwrite(path, canvas)) std::fprintf(stderr, "nae-eval: cannot write %s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "nae-eval: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto num = [&](double& v) {
      const char* s = next();
      if (!parse_double(s, v)) {
        std::fprintf(stderr, "nae-eval: bad number for %s: %s\n", a.c_str(), s);
        std::exit(2);
      }
    };
    double v = 0.0;
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--dir") {
      o.dir = next();
    } else if (a == "--scene") {
      o.scene = next();
    } else if (a == "--out") {
      o.out = next();
    } else if (a == "--metric") {
      o.metrics = split(next());
    } else if (a == "--seed") {
      num(v);
      o.seed = static_cast<std::uint64_t>(std::max(0.0, v));
    } else if (a == "--width") {
      num(v);
      o.width = static_cast<int>(v);
    } else if (a == "--height") {
      num(v);
      o.height = static_cast<int>(v);
    } else if (a == "--brightness") {
      num(o.brightness);
    } else if (a == "--illumination") {
      num(o.illumination);
    } else if (a == "--exposures") {
      num(v);
      o.exposures = static_cast<unsigned>(std::clamp(v, 2.0, 1000.0));
    } else if (a == "--gains") {
      num(v);
      o.gains = static_cast<unsigned>(std::clamp(v, 1.0, 1000.0));
    } else if (a == "--seeds") {
      num(v);
      o.seeds = static_cast<unsigned>(std::clamp(v, 1.0, 100.0));
    } else if (a == "--exposure-min") {
      num(o.limits.exposure_min_us);
    } else if (a == "--exposure-max") {
      num(o.limits.exposure_max_us);
    } else if (a == "--gain-min") {
      num(o.limits.gain_min_db);
    } else if (a == "--gain-max") {
      num(o.limits.gain_max_db);
    } else {
      std::fprintf(stderr, "nae-eval: unknown option %s\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (o.metrics.empty())
    o.metrics = {"noise-aware", "gradient",  "gradient-entropy", "noise-aware-robust", "mean",
                 "shim2014",    "zhang2017", "kim2018"};
  std::vector<Metric> metrics;
  for (const std::string& n : o.metrics) {
    Metric m;
    m.name = n;
    if (auto k = metric_kind_from_string(n)) {
      MetricParams p;
      p.kind = *k;
      m.qm = std::make_unique<QualityMetric>(p);
      m.name = to_string(*k);
    } else {
      std::fprintf(stderr, "nae-eval: unknown metric '%s'\n", n.c_str());
      return 2;
    }
    metrics.push_back(std::move(m));
  }
  if (o.dir.empty() && (o.width < 3 || o.height < 3 || o.width > 8192 || o.height > 8192)) {
    std::fprintf(stderr, "nae-eval: frame size must be 3..8192\n");
    return 2;
  }

  // Axes and a way to produce the frames of one grid cell.
  std::vector<double> exps, gains;
  std::vector<Frame> dir_frames;
  std::unique_ptr<sim::CameraSimulator> simulator;
  if (!o.dir.empty()) {
    if (!load_dir(o.dir, exps, gains, dir_frames)) return 1;
  } else {
    sim::SceneLoadOptions so;
    so.width = o.width;
    so.height = o.height;
    so.brightness_e_per_us = o.brightness;
    sim::SceneLoadResult sr = sim::load_or_make_scene(o.scene, so, o.seed);
    if (!sr.ok()) {
      std::fprintf(stderr, "nae-eval: %s\n", sr.error.c_str());
      return 1;
    }
    sim::SimParams sp;
    sp.limits = o.limits;
    sp.illumination = o.illumination;
    sp.seed = o.seed;
    simulator = std::make_unique<sim::CameraSimulator>(std::move(sr.scene), sp);
    if (!simulator->last_error().empty())
      std::fprintf(stderr, "nae-eval: warning: %s\n", simulator->last_error().c_str());
    simulator->set_illumination(o.illumination);
    const ControlLimits& l = simulator->params().limits;
    const double emin = l.exposure_min_us, emax = simulator->max_exposure_us();
    for (unsigned ei = 0; ei < o.exposures; ++ei)
      exps.push_back(emin * std::pow(emax / emin, static_cast<double>(ei) / (o.exposures - 1)));
    for (unsigned gi = 0; gi < o.gains; ++gi)
      gains.push_back(o.gains == 1
                          ? l.gain_min_db
                          : l.gain_min_db + (l.gain_max_db - l.gain_min_db) * gi / (o.gains - 1));
  }
  const std::size_t ne = exps.size(), ng = gains.size(), nm = metrics.size();
  std::vector<Cell> cells(ne * ng);
  for (std::size_t gi = 0; gi < ng; ++gi)
    for (std::size_t ei = 0; ei < ne; ++ei) {
      Cell& c = cells[gi * ne + ei];
      c.value = {exps[ei], gains[gi]};
      c.score.assign(nm, 0.0);
      c.valid.assign(nm, true);
    }

  QualityMetric noise_probe;  // sigma and mean of every frame, for the table
  auto score_frame = [&](Cell& c, const ImageView& v) {
    for (std::size_t m = 0; m < nm; ++m) {
      const MetricResult r = metrics[m].qm->evaluate(v);
      c.score[m] += r.score;
      c.valid[m] = c.valid[m] && r.valid;
    }
    const MetricResult p = noise_probe.evaluate(v);
    c.mean += p.mean;
    c.noise += p.noise;
    ++c.frames;
    c.present = true;
  };
  if (simulator) {
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(simulator->width()) *
                                  simulator->height());
    const ImageView v(buf.data(), simulator->width(), simulator->height(), simulator->width(), 1);
    for (Cell& c : cells)
      for (unsigned s = 0; s < o.seeds; ++s) {
        simulator->render(c.value, o.seed * 1000003u + s, buf.data(), simulator->width(),
                          sim::PixelFormat::GRAY8);
        score_frame(c, v);
      }
  } else {
    for (const Frame& f : dir_frames) {
      const std::size_t ei = static_cast<std::size_t>(
          std::lower_bound(exps.begin(), exps.end(), f.value.exposure_us) - exps.begin());
      const std::size_t gi = static_cast<std::size_t>(
          std::lower_bound(gains.begin(), gains.end(), f.value.gain_db) - gains.begin());
      score_frame(cells[gi * ne + ei], ImageView(f.px.data(), f.w, f.h, f.w, 1));
    }
  }
  for (Cell& c : cells)
    if (c.frames) {
      for (double& s : c.score) s /= c.frames;
      c.mean /= c.frames;
      c.noise /= c.frames;
    }

  std::printf(
      "# nae-eval: %zu exposures x %zu gains, %s\n", ne, ng,
      o.dir.empty() ? (o.scene.empty() ? "procedural scene" : o.scene.c_str()) : o.dir.c_str());
  std::printf("%-18s %8s %12s %12s %8s %8s %6s\n", "metric", "gain_dB", "exposure_us", "score",
              "mean", "sigma", "valid");
  std::vector<std::size_t> best(nm, 0);
  for (std::size_t m = 0; m < nm; ++m) {
    bool found = false;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const Cell& c = cells[i];
      if (!c.present || !c.valid[m]) continue;
      if (!found || c.score[m] > cells[best[m]].score[m]) best[m] = i;
      found = true;
    }
    const Cell& b = cells[best[m]];
    std::printf("%-18s %8.2f %12.1f %12.6f %8.1f %8.3f %6s\n", metrics[m].name.c_str(),
                b.value.gain_db, b.value.exposure_us, b.score[m], b.mean, b.noise,
                found ? "yes" : "none");
  }

  if (!o.out.empty()) {
    const std::string csv = o.out + "-surface.csv";
    std::ofstream f(csv);
    f << "exposure_us,gain_db,mean,sigma";
    for (const Metric& m : metrics) f << ',' << m.name << ',' << m.name << "_valid";
    f << '\n';
    for (const Cell& c : cells) {
      if (!c.present) continue;
      f << c.value.exposure_us << ',' << c.value.gain_db << ',' << c.mean << ',' << c.noise;
      for (std::size_t m = 0; m < nm; ++m) f << ',' << c.score[m] << ',' << (c.valid[m] ? 1 : 0);
      f << '\n';
    }
    if (!f) {
      std::fprintf(stderr, "nae-eval: cannot write %s\n", csv.c_str());
      return 1;
    }
    for (std::size_t m = 0; m < nm; ++m)
      write_heatmap(o.out + "-" + metrics[m].name + ".png", metrics[m].name, cells, m, ne, ng,
                    best[m], exps, gains);
  }
  return 0;
}

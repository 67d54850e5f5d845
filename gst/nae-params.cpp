// The core's metric and controller parameters as GObject properties.  One
// table, so names, ranges and defaults (taken from the core's structs, which
// hold the paper's values) live in one place.  Ranges follow the core's
// validate(); open bounds are approximated by the nearest usable value and
// cross-parameter rules (tau-low <= tau-high, ...) are checked per frame.
#include "nae-engine.h"

#include <cstddef>

namespace nae::gst {

namespace {

enum class Kind { Double, Int, Uint };

struct Param {
  Kind kind;
  const char* name;
  const char* nick;
  const char* blurb;
  double minimum, maximum;
  double* (*d)(Settings&);
  int* (*i)(Settings&);
  unsigned* (*u)(Settings&);
};

#define NAE_DOUBLE(name, nick, blurb, lo, hi, field) \
  {Kind::Double, name, nick, blurb, lo, hi, [](Settings& s) -> double* { return &s.field; }, nullptr, nullptr}
#define NAE_INT(name, nick, blurb, lo, hi, field) \
  {Kind::Int, name, nick, blurb, lo, hi, nullptr, [](Settings& s) -> int* { return &s.field; }, nullptr}
#define NAE_UINT(name, nick, blurb, lo, hi, field) \
  {Kind::Uint, name, nick, blurb, lo, hi, nullptr, nullptr, [](Settings& s) -> unsigned* { return &s.field; }}

const Param kParams[] = {
    // Metric (paper Sec. III, defaults Sec. IV).
    NAE_DOUBLE("gamma", "Gradient threshold",
               "Activation threshold of the gradient mapping, eq. 1 (normalised gradient, [0, 1))",
               0.0, 0.999, metric.gamma),
    NAE_DOUBLE("lambda", "Gradient mapping steepness", "lambda of eq. 1 (> 0)", 1e-3, 1e9,
               metric.lambda),
    NAE_INT("grid-rows", "Grid rows", "Rows of the cell grid of eq. 3 (N_C = rows x cols)", 1, 1024,
            metric.grid_rows),
    NAE_INT("grid-cols", "Grid columns", "Columns of the cell grid of eq. 3", 1, 1024,
            metric.grid_cols),
    NAE_DOUBLE("percentile", "Homogeneous percentile",
               "p of eq. 6: pixels with gradient at or below this quantile are homogeneous ((0, 1])",
               1e-6, 1.0, metric.percentile),
    NAE_INT("tau-low", "Unsaturated lower bound", "tau_l of eq. 7, 8-bit code value (<= tau-high)",
            0, 255, metric.tau_low),
    NAE_INT("tau-high", "Unsaturated upper bound", "tau_h of eq. 7, 8-bit code value", 0, 255,
            metric.tau_high),
    NAE_DOUBLE("k-gradient", "K_g", "Gradient term scale K_g (eq. 3)", 0.0, 1e6, metric.k_gradient),
    NAE_DOUBLE("k-entropy", "K_e", "Entropy term scale K_e (eq. 4); 1/8 maps it to [0, 1]", 0.0,
               1e6, metric.k_entropy),
    NAE_DOUBLE("alpha", "alpha", "Weight of the gradient term against the entropy term, eq. 9",
               0.0, 1.0, metric.alpha),
    NAE_DOUBLE("beta", "beta", "Weight of the noise term, eq. 9", 0.0, 1e6, metric.beta),
    NAE_DOUBLE("gradient-ratio-cap", "Gradient ratio cap",
               "Cap on E(G)/s(G) when the cell means are (nearly) uniform (not in the paper; > 0)",
               1e-6, 1e9, metric.gradient_ratio_cap),
    NAE_DOUBLE("min-noise-fraction", "Minimum noise sample fraction",
               "Whole-image Immerkaer estimate when fewer than this fraction of pixels are "
               "homogeneous and unsaturated (authors' MATLAB: 1e-4)",
               0.0, 1.0, metric.min_noise_fraction),
    // Nelder-Mead search (paper Algorithm 1).
    NAE_DOUBLE("epsilon", "epsilon", "Initial simplex step scale of Algorithm 1 (> 0)", 1e-6, 1e3,
               nm.epsilon),
    NAE_DOUBLE("min-initial-step", "Minimum initial step",
               "Smallest initial simplex step, normalised units ((0, max-initial-step])", 1e-6, 1.0,
               nm.min_initial_step),
    NAE_DOUBLE("max-initial-step", "Maximum initial step",
               "Largest initial simplex step, normalised units (<= 1)", 1e-6, 1.0,
               nm.max_initial_step),
    NAE_DOUBLE("reflection", "Reflection", "Nelder-Mead reflection coefficient (> 0)", 1e-6, 100.0,
               nm.reflection),
    NAE_DOUBLE("expansion", "Expansion",
               "Nelder-Mead expansion coefficient (> 1 and > reflection)", 1.0, 100.0,
               nm.expansion),
    NAE_DOUBLE("contraction", "Contraction", "Nelder-Mead contraction coefficient ((0, 1))", 1e-6,
               0.999999, nm.contraction),
    NAE_DOUBLE("shrink", "Shrink", "Nelder-Mead shrink coefficient ((0, 1))", 1e-6, 0.999999,
               nm.shrink),
    NAE_UINT("polish-restarts", "Polish restarts",
             "Times the simplex is rebuilt around the best vertex after the first convergence",
             0, 1000, nm.polish_restarts),
    NAE_DOUBLE("polish-step", "Polish step",
               "Step of the rebuilt simplex, normalised units ((0, 1])", 1e-6, 1.0,
               nm.polish_step),
    NAE_DOUBLE("simplex-tolerance", "Simplex tolerance",
               "Stop when every vertex is this close to the best, normalised units", 0.0, 1.0,
               nm.simplex_tolerance),
    NAE_DOUBLE("score-tolerance", "Score tolerance",
               "Stop when f_best - f_worst is below this, relative to max(1, |f_best|)", 0.0, 1e6,
               nm.score_tolerance),
    NAE_UINT("max-evaluations", "Maximum evaluations", "Trial points scored per search at most",
             3, 100000, nm.max_evaluations),
    NAE_UINT("discard-frames", "Discard frames",
             "Frames of a trial point discarded after its values are known to be in effect", 0,
             1000, nm.settle_frames),
    NAE_UINT("average-frames", "Average frames", "Frames averaged per trial point", 1, 1000,
             nm.average_frames),
    NAE_UINT("command-timeout-frames", "Command timeout frames",
             "Resend a command whose frames have not arrived after this many frames (0: never)",
             0, 100000, nm.command_timeout_frames),
    NAE_DOUBLE("usable-mean-min", "Usable mean minimum",
               "Frames darker than this mean cannot be ranked: pre-seek brightness first", 0.0,
               255.0, nm.usable_mean_min),
    NAE_DOUBLE("usable-mean-max", "Usable mean maximum",
               "Frames brighter than this mean cannot be ranked", 0.0, 255.0, nm.usable_mean_max),
    NAE_DOUBLE("usable-target-mean", "Usable target mean",
               "Mean intensity the pre-seek steps towards (between usable-mean-min and -max)", 0.0,
               255.0, nm.usable_target_mean),
    NAE_UINT("max-preseek-steps", "Maximum pre-seek steps",
             "Brightness steps before the simplex is built, at most", 0, 1000,
             nm.max_preseek_steps),
    NAE_DOUBLE("degenerate-ratio", "Degenerate ratio",
               "Rebuild a vertex when the simplex area is below this x (longest edge)^2 ([0, 0.5))",
               0.0, 0.499999, nm.degenerate_ratio),
    NAE_UINT("max-reseeds", "Maximum reseeds", "Degenerate-simplex rebuilds per search, at most",
             0, 1000, nm.max_reseeds),
    NAE_DOUBLE("scene-change-mean", "Scene change mean",
               "Restart when the mean intensity moves by more than this (8-bit values)", 1e-6,
               255.0, nm.scene_change_mean),
    NAE_DOUBLE("scene-change-score", "Scene change score",
               "Restart when the score moves by more than this x max(1, |reference score|) (and 4 "
               "standard errors)",
               1e-6, 1e6, nm.scene_change_score),
    NAE_UINT("scene-change-frames", "Scene change frames",
             "Frames per scene-change window; that many changed windows in a row restart the "
             "search",
             1, 64, nm.scene_change_frames),
    NAE_UINT("reference-frames", "Reference frames",
             "Frames at the held point that give the scene-change reference", 2, 64,
             nm.reference_frames),
    // Mean-brightness baseline (controller=mean-brightness).
    NAE_DOUBLE("target-mean", "Target mean", "mean-brightness: target mean intensity ((0, 255))",
               1e-3, 254.999, mean.target_mean),
    NAE_DOUBLE("damping", "Damping",
               "mean-brightness: fraction of the log correction applied per update ((0, 1])", 1e-6,
               1.0, mean.damping),
    NAE_DOUBLE("dead-band", "Dead band",
               "mean-brightness: relative error counted as on target ([0, 1))", 0.0, 0.999999,
               mean.dead_band),
    NAE_DOUBLE("response-gamma", "Response gamma",
               "mean-brightness: output ~ light^(1/gamma) (1: linear camera)", 1e-3, 100.0,
               mean.response_gamma),
    NAE_DOUBLE("exposure-stage-max", "Exposure stage maximum (us)",
               "mean-brightness: raise exposure to this before gain, us (0: exposure-max)", 0.0,
               1e7, mean.exposure_stage_max_us),
    NAE_UINT("locked-frames", "Locked frames",
             "mean-brightness: frames on target before it reports converged", 0, 100000,
             mean.locked_frames),
};

#undef NAE_DOUBLE
#undef NAE_INT
#undef NAE_UINT

constexpr std::size_t kCount = sizeof kParams / sizeof kParams[0];

}  // namespace

void table_install(GObjectClass* klass, guint first_id, GParamFlags flags) {
  Settings defaults;
  for (std::size_t k = 0; k < kCount; ++k) {
    const Param& p = kParams[k];
    GParamSpec* spec = nullptr;
    switch (p.kind) {
      case Kind::Double:
        spec = g_param_spec_double(p.name, p.nick, p.blurb, p.minimum, p.maximum, *p.d(defaults),
                                   flags);
        break;
      case Kind::Int:
        spec = g_param_spec_int(p.name, p.nick, p.blurb, static_cast<gint>(p.minimum),
                                static_cast<gint>(p.maximum), *p.i(defaults), flags);
        break;
      case Kind::Uint:
        spec = g_param_spec_uint(p.name, p.nick, p.blurb, static_cast<guint>(p.minimum),
                                 static_cast<guint>(p.maximum), *p.u(defaults), flags);
        break;
    }
    g_object_class_install_property(klass, first_id + static_cast<guint>(k), spec);
  }
}

bool table_set(Settings& s, guint index, const GValue* value) {
  if (index >= kCount) return false;
  const Param& p = kParams[index];
  const void* field = nullptr;
  switch (p.kind) {
    case Kind::Double: *p.d(s) = g_value_get_double(value); field = p.d(s); break;
    case Kind::Int: *p.i(s) = g_value_get_int(value); field = p.i(s); break;
    case Kind::Uint: *p.u(s) = g_value_get_uint(value); field = p.u(s); break;
  }
  // A metric parameter: the engine rebuilds the metric (and its LUT) only then.
  const auto* f = static_cast<const char*>(field);
  const auto* m = reinterpret_cast<const char*>(&s.metric);
  if (f >= m && f < m + sizeof s.metric) ++s.metric_serial;
  return true;
}

bool table_get(const Settings& s, guint index, GValue* value) {
  if (index >= kCount) return false;
  const Param& p = kParams[index];
  Settings& m = const_cast<Settings&>(s);  // accessors are shared with table_set
  switch (p.kind) {
    case Kind::Double: g_value_set_double(value, *p.d(m)); break;
    case Kind::Int: g_value_set_int(value, *p.i(m)); break;
    case Kind::Uint: g_value_set_uint(value, *p.u(m)); break;
  }
  return true;
}

}  // namespace nae::gst

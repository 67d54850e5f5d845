// docs/algorithm.md quotes the parameters' defaults; the code is their one
// source.  Every table under a marker line `<!-- params: STRUCT -->` must list
// each field of STRUCT registered below, once, with the value a
// default-constructed STRUCT has (to the digits the doc prints), and name no
// field that does not exist.  Prose of the form "`name` = 2" or
// "`name` (default 0)" is checked the same way.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "control/gradient_ascent_controller.hpp"
#include "control/ladder_search_controller.hpp"
#include "control/mean_brightness_controller.hpp"
#include "control/nelder_mead_controller.hpp"
#include "control/delay_watch.hpp"
#include "control/gain_scale_watch.hpp"
#include "control/response_watch.hpp"
#include "metric/hold_watch.hpp"
#include "metric/pca_noise_estimator.hpp"
#include "metric/plane_scan.hpp"
#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"

#ifndef NAE_ALGORITHM_DOC
#error "NAE_ALGORITHM_DOC must name docs/algorithm.md"
#endif

namespace nae {
namespace {

// A default as the doc must write it: a number, or a word (enumerator).
struct Default {
  double number = 0.0;
  std::string word;  // non-empty: an enumerator name, compared as text
};
using Registry = std::map<std::string, Default>;

Default num(double v) { return {v, ""}; }
Default word(const char* w) { return {0.0, w}; }

std::map<std::string, Registry> registries() {
  std::map<std::string, Registry> r;
  {
    const MetricParams d;
    r["MetricParams"] = {
        {"kind", word("NoiseAware")}, {"gamma", num(d.gamma)}, {"lambda", num(d.lambda)},
        {"grid_rows", num(d.grid_rows)}, {"grid_cols", num(d.grid_cols)},
        {"k_gradient", num(d.k_gradient)}, {"k_entropy", num(d.k_entropy)},
        {"percentile", num(d.percentile)}, {"tau_low", num(d.tau_low)}, {"tau_high", num(d.tau_high)},
        {"alpha", num(d.alpha)}, {"beta", num(d.beta)},
        {"gradient_ratio_cap", num(d.gradient_ratio_cap)},
        {"min_noise_fraction", num(d.min_noise_fraction)},
        {"min_noise_samples", num(d.min_noise_samples)}, {"robust_noise_z", num(d.robust_noise_z)},
        {"noise_method", word("Masked")}, {"reference", word("Default")}};
    EXPECT_EQ(d.kind, MetricKind::NoiseAware);
    EXPECT_EQ(d.noise_method, NoiseMethod::Masked);
    EXPECT_EQ(d.reference, MetricReference::Default);
  }
  {
    const NelderMeadParams d;
    r["NelderMeadParams"] = {
        {"epsilon", num(d.epsilon)}, {"min_initial_step", num(d.min_initial_step)},
        {"max_initial_step", num(d.max_initial_step)}, {"reflection", num(d.reflection)},
        {"expansion", num(d.expansion)}, {"contraction", num(d.contraction)},
        {"shrink", num(d.shrink)}, {"simplex_tolerance", num(d.simplex_tolerance)},
        {"score_tolerance", num(d.score_tolerance)}, {"max_evaluations", num(d.max_evaluations)},
        {"settle_frames", num(d.settle_frames)}, {"average_frames", num(d.average_frames)},
        {"start_frames", num(d.start_frames)},
        {"command_timeout_frames", num(d.command_timeout_frames)},
        {"usable_mean_min", num(d.usable_mean_min)}, {"usable_mean_max", num(d.usable_mean_max)},
        {"usable_target_mean", num(d.usable_target_mean)},
        {"max_preseek_steps", num(d.max_preseek_steps)},
        {"degenerate_ratio", num(d.degenerate_ratio)}, {"max_reseeds", num(d.max_reseeds)},
        {"polish_restarts", num(d.polish_restarts)}, {"polish_step", num(d.polish_step)},
        {"ridge_tie", num(d.ridge_tie)}, {"max_ridge_steps", num(d.max_ridge_steps)},
        {"max_confirms", num(d.max_confirms)}, {"max_shrink_confirms", num(d.max_shrink_confirms)},
        {"scene_change_mean", num(d.scene_change_mean)},
        {"scene_change_score", num(d.scene_change_score)},
        {"scene_change_frames", num(d.scene_change_frames)},
        {"reference_frames", num(d.reference_frames)}};
  }
  {
    const MeanBrightnessParams d;
    r["MeanBrightnessParams"] = {
        {"target_mean", num(d.target_mean)}, {"damping", num(d.damping)},
        {"dead_band", num(d.dead_band)}, {"response_gamma", num(d.response_gamma)},
        {"exposure_stage_max_us", num(d.exposure_stage_max_us)},
        {"locked_frames", num(d.locked_frames)}, {"settle_frames", num(d.settle_frames)}};
  }
  {
    const GradientAscentParams d;
    r["GradientAscentParams"] = {
        {"probe", num(d.probe)}, {"initial_step", num(d.initial_step)}, {"max_step", num(d.max_step)},
        {"min_step", num(d.min_step)}, {"grow", num(d.grow)}, {"shrink", num(d.shrink)},
        {"max_evaluations", num(d.max_evaluations)}, {"settle_frames", num(d.settle_frames)},
        {"command_timeout_frames", num(d.command_timeout_frames)}};
  }
  {
    const sim::SensorParams d;
    r["SensorParams"] = {
        {"full_well_e", num(d.full_well_e)}, {"read_noise_e", num(d.read_noise_e)},
        {"quantum_efficiency", num(d.quantum_efficiency)},
        {"dark_current_e_per_s", num(d.dark_current_e_per_s)}, {"adc_bits", num(d.adc_bits)},
        {"k0_dn_per_e", num(d.k0_dn_per_e)}, {"response", word("SRGB")}};
    EXPECT_EQ(d.response, sim::ResponseCurve::SRGB);
  }
  {
    const LadderSearchParams d;
    r["LadderSearchParams"] = {
        {"rung_stops", num(d.rung_stops)}, {"max_jump_stops", num(d.max_jump_stops)},
        {"usable_mean_min", num(d.usable_mean_min)}, {"usable_mean_max", num(d.usable_mean_max)},
        {"usable_target_mean", num(d.usable_target_mean)},
        {"past_peak_mean_climbing", num(d.past_peak_mean_climbing)},
        {"past_peak_mean_descending", num(d.past_peak_mean_descending)},
        {"min_mean_follow", num(d.min_mean_follow)},
        {"drop_sds", num(d.drop_sds)}, {"tie_sds", num(d.tie_sds)},
        {"falling_rungs", num(d.falling_rungs)}, {"beyond_rungs", num(d.beyond_rungs)},
        {"refine_probes", num(d.refine_probes)},
        {"min_refine_stops", num(d.min_refine_stops)}, {"max_remeasures", num(d.max_remeasures)},
        {"max_probes", num(d.max_probes)}, {"spread_prior_sd", num(d.spread_prior_sd)},
        {"spread_prior_dof", num(d.spread_prior_dof)}, {"probe_frames", num(d.probe_frames)},
        {"settle_frames", num(d.settle_frames)},
        {"reuse_previous_frames", word(d.reuse_previous_frames ? "true" : "false")},
        {"pipeline_probes", word(d.pipeline_probes ? "true" : "false")},
        {"command_timeout_frames", num(d.command_timeout_frames)}};
  }
  {
    const HoldWatchParams d;
    r["HoldWatchParams"] = {
        {"full_interval", num(d.full_interval)}, {"warmup_frames", num(d.warmup_frames)},
        {"reference_frames", num(d.reference_frames)}, {"calm_frames", num(d.calm_frames)},
        {"rebase_frames", num(d.rebase_frames)}, {"mean_floor", num(d.mean_floor)},
        {"histogram_floor", num(d.histogram_floor)}, {"detail_floor", num(d.detail_floor)},
        {"z", num(d.z)}};
  }
  // Constants of the automatic hold interval (hold_watch.hpp), as a table of their own.
  r["AutoHoldInterval"] = {{"kAutoHoldBudgetUs", num(kAutoHoldBudgetUs)},
                           {"kAutoHoldIntervalMin", num(kAutoHoldIntervalMin)},
                           {"kAutoHoldIntervalMax", num(kAutoHoldIntervalMax)},
                           {"kMetricCostSamples", num(MetricCost::kMetricCostSamples)}};
  // The pair-table threshold of the intensity histogram (plane_scan.hpp), prose only.
  r["IntensityCounter"] = {
      {"kPairMinPixels", num(static_cast<double>(detail::IntensityCounter::kPairMinPixels))}};
  {
    const ResponseWatchParams d;
    r["ResponseWatchParams"] = {
        {"min_step_db", num(d.min_step_db)}, {"flat_fraction", num(d.flat_fraction)},
        {"min_mean", num(d.min_mean)}, {"max_mean", num(d.max_mean)},
        {"max_clip_fraction", num(d.max_clip_fraction)},
        {"exposure_quantum_us", num(d.exposure_quantum_us)},
        {"confirmations", num(d.confirmations)}, {"min_frames", num(d.min_frames)}};
  }
  {
    const DelayWatchParams d;
    r["DelayWatchParams"] = {
        {"min_step_stops", num(d.min_step_stops)}, {"moved_log2", num(d.moved_log2)},
        {"stable_log2", num(d.stable_log2)}, {"min_mean", num(d.min_mean)},
        {"max_mean", num(d.max_mean)}, {"max_wait_frames", num(d.max_wait_frames)},
        {"max_settle_frames", num(d.max_settle_frames)}, {"max_give_ups", num(d.max_give_ups)}};
  }
  {
    const GainScaleWatchParams d;
    r["GainScaleWatchParams"] = {
        {"min_mean", num(d.min_mean)}, {"max_mean", num(d.max_mean)},
        {"max_clip_fraction", num(d.max_clip_fraction)}, {"min_frames", num(d.min_frames)},
        {"steady_fraction", num(d.steady_fraction)},
        {"max_bracket_stops", num(d.max_bracket_stops)},
        {"min_bracket_log2", num(d.min_bracket_log2)}, {"min_step_db", num(d.min_step_db)},
        {"estimates_needed", num(d.estimates_needed)}, {"agreement", num(d.agreement)},
        {"history", num(d.history)}};
  }
  {
    // Quoted in prose only (the PCA estimator section).
    const PcaNoiseParams d;
    r["PcaNoiseParams"] = {
        {"patch_size", num(d.patch_size)}, {"max_patches", num(static_cast<double>(d.max_patches))},
        {"min_patches", num(static_cast<double>(d.min_patches))},
        {"keep_quantile", num(d.keep_quantile)}, {"refine_iterations", num(d.refine_iterations)}};
  }
  return r;
}

std::vector<std::string> read_lines() {
  std::ifstream in(NAE_ALGORITHM_DOC);
  EXPECT_TRUE(in.good()) << NAE_ALGORITHM_DOC;
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::vector<std::string> cells_of(const std::string& row) {
  std::vector<std::string> cells;
  std::string cur;
  for (std::size_t i = 1; i < row.size(); ++i) {  // row[0] is the leading '|'
    if (row[i] == '\\' && i + 1 < row.size() && row[i + 1] == '|') {
      cur += '|';
      ++i;
    } else if (row[i] == '|') {
      cells.push_back(cur);
      cur.clear();
    } else {
      cur += row[i];
    }
  }
  return cells;
}

std::vector<std::string> backticked(const std::string& cell) {
  static const std::regex re("`([A-Za-z_][A-Za-z0-9_]*)`");
  std::vector<std::string> out;
  for (std::sregex_iterator it(cell.begin(), cell.end(), re), end; it != end; ++it)
    out.push_back((*it)[1]);
  return out;
}

// The numbers written in a cell, with the tolerance their printed digits allow.
struct Printed {
  double value;
  double tolerance;
};
std::vector<Printed> numbers_in(const std::string& cell) {
  static const std::regex re("(^|[^A-Za-z0-9_.^])(-?[0-9]+(\\.[0-9]+)?(e[-+]?[0-9]+)?)");
  std::vector<Printed> out;
  for (std::sregex_iterator it(cell.begin(), cell.end(), re), end; it != end; ++it) {
    const std::string text = (*it)[2];
    const std::string frac = (*it)[3];
    const std::string expo = (*it)[4];
    const double scale = expo.empty() ? 1.0 : std::pow(10.0, std::stod(expo.substr(1)));
    const int decimals = frac.empty() ? 0 : static_cast<int>(frac.size()) - 1;
    out.push_back({std::stod(text), 0.5 * std::pow(10.0, -decimals) * scale});
  }
  return out;
}

bool matches(const Default& d, const Printed& p) {
  return std::abs(d.number - p.value) <= p.tolerance + 1e-12 * std::abs(d.number);
}

TEST(AlgorithmDoc, ParameterTablesMatchTheCode) {
  const auto regs = registries();
  const auto lines = read_lines();
  std::set<std::string> seen_tables;
  static const std::regex marker("<!-- params: ([A-Za-z]+) -->");
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::smatch m;
    if (!std::regex_search(lines[i], m, marker)) continue;
    const std::string table = m[1];
    SCOPED_TRACE("table " + table + " at docs/algorithm.md:" + std::to_string(i + 1));
    const auto reg = regs.find(table);
    ASSERT_NE(reg, regs.end()) << "no registry for " << table;
    seen_tables.insert(table);
    std::set<std::string> listed;
    std::size_t j = i + 1;
    while (j < lines.size() && lines[j].rfind("|", 0) != 0) ++j;
    for (j += 2; j < lines.size() && lines[j].rfind("|", 0) == 0; ++j) {  // skip header and rule
      const auto cells = cells_of(lines[j]);
      ASSERT_GE(cells.size(), 2u) << lines[j];
      const auto names = backticked(cells[0]);
      if (names.empty()) continue;  // a row about something that is not a field
      const auto values = numbers_in(cells[1]);
      const auto words = backticked(cells[1]);
      for (std::size_t k = 0; k < names.size(); ++k) {
        const std::string& name = names[k];
        SCOPED_TRACE("line " + std::to_string(j + 1) + ": " + name);
        const auto field = reg->second.find(name);
        ASSERT_NE(field, reg->second.end()) << table << " has no field " << name;
        EXPECT_TRUE(listed.insert(name).second) << name << " listed twice";
        if (!field->second.word.empty()) {
          ASSERT_LT(k, words.size()) << "no enumerator written for " << name;
          EXPECT_EQ(words[k], field->second.word);
        } else {
          ASSERT_LT(k, values.size()) << "no number written for " << name;
          EXPECT_TRUE(matches(field->second, values[k]))
              << "doc " << values[k].value << ", code " << field->second.number;
        }
      }
    }
    if (table == "PcaNoiseParams") continue;
    for (const auto& [name, d] : reg->second)
      EXPECT_TRUE(listed.count(name)) << table << "." << name << " missing from its table";
  }
  for (const char* t : {"MetricParams", "NelderMeadParams", "MeanBrightnessParams",
                        "GradientAscentParams", "SensorParams", "LadderSearchParams",
                        "HoldWatchParams", "AutoHoldInterval", "ResponseWatchParams", "DelayWatchParams",
                        "GainScaleWatchParams"})
    EXPECT_TRUE(seen_tables.count(t)) << "no table for " << t;
}

TEST(AlgorithmDoc, ProseDefaultsMatchTheCode) {
  const auto regs = registries();
  // A name quoted in prose must mean one value: skip names whose defaults differ
  // between structs (max_evaluations: 30 for Nelder-Mead, 40 for gradient ascent).
  std::map<std::string, std::vector<Default>> by_name;
  for (const auto& [table, reg] : regs)
    for (const auto& [name, d] : reg) by_name[name].push_back(d);
  static const std::regex re("`([A-Za-z_][A-Za-z0-9_]*)` *(=|\\(default) *(-?[0-9][0-9,]*(\\.[0-9]+)?)");
  const auto lines = read_lines();
  int checked = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    for (std::sregex_iterator it(l.begin(), l.end(), re), end; it != end; ++it) {
      const auto found = by_name.find((*it)[1]);
      if (found == by_name.end()) continue;
      std::string text = (*it)[3];
      text.erase(std::remove(text.begin(), text.end(), ','), text.end());
      const std::string frac = (*it)[4];
      const Printed p{std::stod(text), 0.5 * std::pow(10.0, -(frac.empty() ? 0 : static_cast<int>(frac.size()) - 1))};
      bool any = false;
      for (const Default& d : found->second) any = any || matches(d, p);
      EXPECT_TRUE(any) << "docs/algorithm.md:" << i + 1 << ": `" << (*it)[1] << "` = " << p.value
                       << " but the code's default differs";
      ++checked;
    }
  }
  EXPECT_GT(checked, 3);  // the prose does quote defaults; a broken pattern would find none
}

}  // namespace
}  // namespace nae

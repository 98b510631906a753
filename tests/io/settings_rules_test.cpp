// The key tables' numeric rules (src/io/settings/settings_keys.cpp) and the core validate()s of the
// settings structs (MppiSettings, LmpcSettings, PiSettings, QualitySettings, EstimatorSettings)
// agree at every boundary: a value at a table's min/max (or 0 for ">= 0") is accepted by both, one
// step outside is refused by both. A rule changed in one place and not the other fails here.
#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

#include "r2r/io/settings_keys.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/quality.hpp"

namespace {

using r2r::io::KeyBoundary;

// Where the core struct deliberately has no rule for the table's outside value (the table's bound
// is an I/O limit on work or a TOML limit, or the struct's own rule is looser by design): key and
// outside value. validate() must accept exactly these; if it gains the rule, remove the entry.
const std::set<std::string> kCoreHasNoSuchRule = {
    "mppi.samples = 10000001",       // io::limits::kMaxSamples: work/memory bound of a file (r2r run)
    "mppi.horizon = 1",              // the struct takes >= 1 move (H = 2); a file's horizon >= 2, as every controller's
    "mppi.horizon = 10001",          // io::limits::kMaxHorizon
    "mppi.iterations = 1001",        // io::limits::kMaxIterations
    "mppi.seed = 9223372036854775808",  // TOML integers end at 2^63 - 1; the struct's seed is any uint64
    "lmpc.horizon = 10001",
    "lmpc_l1.horizon = 10001",
    "lmpc.sparse_qp_max_iter = 1000001",  // io::limits::kMaxQpIterations
    "lmpc_l1.sparse_qp_max_iter = 1000001",
    "lmpc.qp_max_iter = 1000001",
    "lmpc_l1.qp_max_iter = 1000001",
    "lmpc_l1.q_l1 = 0",  // the struct's 0 means "[cost]'s q_L1 (100 Q_11)"; a file gives a value > 0 or none
};

// Where validate() is stricter than the table can say (Rule has > 0 and >= 0 only): the inside value
// it refuses, with the rule's words in its docs row. Each must still refuse the outside value.
const std::set<std::string> kCoreStricterInside = {
    "mppi.collapse_ess = 1e-300",         // ">= 1" (docs: "(>= 1)")
    "mppi.collapse_target_ess = 1e-300",  // "in [1, samples]" with a remedy
};

// The lines a key's joint rules need (parameter_samples > 1 needs an uncertainty).
const std::map<std::string, std::map<std::string, std::string>> kContext = {
    {"mppi", {{"parameter_samples", "uncertainty_ea = 0.1"}, {"collapse_target_ess", "on_collapse = \"ess_temperature\""}}},
};

TEST(SettingsRules, TableRulesAndCoreValidateAgreeAtEveryBoundary) {
  int checked = 0;
  std::set<std::string> allowed_seen;
  for (const std::string section : {"mppi", "lmpc", "lmpc_l1", "pi", "quality", "estimator"}) {
    const auto ctx = kContext.find(section);
    for (const KeyBoundary& b :
         r2r::io::key_boundaries(section, 3, ctx == kContext.end() ? std::map<std::string, std::string>{} : ctx->second)) {
      const std::string name = b.section + "." + b.key + " = " + b.value;
      SCOPED_TRACE(name);
      ++checked;
      if (b.inside) {
        EXPECT_EQ(b.reader, "") << name << ": the table's own reader refuses a value inside its rule";
        if (kCoreStricterInside.count(name)) {
          allowed_seen.insert(name);
          EXPECT_NE(b.core, "") << name << ": validate() now accepts it: remove it from kCoreStricterInside";
        } else {
          EXPECT_EQ(b.core, "") << name << ": inside the table's rule but refused by the core validate(): " << b.core;
        }
      } else {
        EXPECT_NE(b.reader, "") << name << ": outside the table's rule but its reader accepts it";
        if (kCoreHasNoSuchRule.count(name)) {
          allowed_seen.insert(name);
          EXPECT_EQ(b.core, "") << name << ": validate() now refuses it (" << b.core << "): remove it from kCoreHasNoSuchRule";
        } else {
          EXPECT_NE(b.core, "") << name << ": outside the table's rule but the core validate() accepts it";
        }
      }
    }
  }
  EXPECT_GT(checked, 80);
  for (const auto* list : {&kCoreHasNoSuchRule, &kCoreStricterInside})
    for (const std::string& name : *list) EXPECT_TRUE(allowed_seen.count(name)) << name << " is listed but no such boundary exists";
}

// The shared limits are the same constants on both sides (the docs table states them).
TEST(SettingsRules, SharedLimitsAreTheCoreConstants) {
  const std::string mppi = r2r::io::settings_keys_markdown("mppi");
  EXPECT_NE(mppi.find("integer in [1, " + std::to_string(r2r::MppiSettings::kMaxThreads) + "]"), std::string::npos);
  EXPECT_NE(mppi.find("integer in [1, " + std::to_string(r2r::MppiSettings::kMaxParameterSamples) + "]"), std::string::npos);
  EXPECT_NE(mppi.find("integer in [" + std::to_string(r2r::LmpcSettings::kMinHorizon) + ", "), std::string::npos);
  const std::string quality = r2r::io::settings_keys_markdown("quality");
  EXPECT_NE(quality.find("integer in [" + std::to_string(r2r::QualitySettings::kMinP) + ", " +
                         std::to_string(r2r::QualitySettings::kMaxP) + "]"),
            std::string::npos);
}

}  // namespace

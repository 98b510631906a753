// [lmpc], [lmpc_l1] and [pi] sections: values read, overrides, defaults, and errors that name
// the file, line and key.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

// toml++ itself, configured as r2r_io uses it (the shared library): the oracle's own TOML reader.
#define TOML_HEADER_ONLY 0
#define TOML_SHARED_LIB 1
#include <toml++/toml.h>

#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/pi.hpp"
#include "r2r/quality.hpp"
#include "r2r/io/scenario_file.hpp"

namespace {

std::string error_of(const std::string& text, bool pi = false) {
  try {
    if (pi) r2r::io::parse_pi_settings(text, "cfg.toml", 6);
    else r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kL1);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(BaselineConfig, LmpcKeysAndL1Overrides) {
  const std::string text = R"(
[lmpc]
horizon = 12
q_tension = 100.0
q_velocity = [1, 2, 3, 4, 5, 6]
terminal_weight = 2.5
du_max = 0.5
r_scale = 10
u_min = -30
u_max = 40
warm_start = false

[lmpc_l1]
horizon = 7
q_l1 = 250.0
)";
  const auto q = r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kQuadratic);
  EXPECT_EQ(q.variant, r2r::LmpcVariant::kQuadratic);
  EXPECT_EQ(q.horizon, 12);
  ASSERT_EQ(q.q.size(), 12u);
  EXPECT_EQ(q.q[0], 100.0);
  EXPECT_EQ(q.q[6], 1.0);
  EXPECT_EQ(q.q[11], 6.0);
  EXPECT_EQ(q.terminal_weight, 2.5);
  EXPECT_EQ(q.du_max, std::vector<double>(6, 0.5));
  EXPECT_EQ(q.r_scale, 10.0);
  EXPECT_EQ(q.u_min, std::vector<double>(6, -30.0));
  EXPECT_EQ(q.u_max, std::vector<double>(6, 40.0));
  EXPECT_FALSE(q.warm_start);
  EXPECT_EQ(q.q_l1, 0.0);  // [lmpc_l1] is not read for the quadratic variant (nor [cost]'s q_L1)
  const auto l1 = r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kL1);
  EXPECT_EQ(l1.variant, r2r::LmpcVariant::kL1);
  EXPECT_EQ(l1.horizon, 7);       // overridden
  EXPECT_EQ(l1.r_scale, 10.0);    // inherited from [lmpc]
  EXPECT_EQ(l1.q_l1, 250.0);
}

TEST(BaselineConfig, DefaultsWithoutSectionsAndTorqueLimitsOff) {
  const auto d = r2r::io::parse_lmpc_settings("", "cfg.toml", 6);
  EXPECT_EQ(d.horizon, 9);
  EXPECT_EQ(d.q, r2r::LmpcSettings::default_q(6));  // [cost]'s defaults: the same Bryson Q
  EXPECT_EQ(d.u_max, std::vector<double>{50.0});
  const auto off = r2r::io::parse_lmpc_settings("[lmpc]\ntorque_limits = false\n", "cfg.toml", 6);
  EXPECT_TRUE(off.u_min.empty());
  EXPECT_TRUE(off.u_max.empty());
  const auto p = r2r::io::parse_pi_settings("[pi]\nkp = 3\nki = [1,2,3,4,5,6]\nanti_windup = \"clamping\"\n", "c", 6);
  EXPECT_EQ(p.kp, std::vector<double>(6, 3.0));
  EXPECT_EQ(p.ki[5], 6.0);
  EXPECT_EQ(p.anti_windup, r2r::AntiWindup::kClamping);
  EXPECT_EQ(p.kv, std::vector<double>{2000.0});  // default kept
}

TEST(BaselineConfig, ErrorsNameFileLineAndKey) {
  std::string e = error_of("[lmpc]\nhorizon = 9\nhorizn = 3\n");
  EXPECT_NE(e.find("cfg.toml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("lmpc.horizn"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  e = error_of("[lmpc]\nhorizon = 1\n");
  EXPECT_NE(e.find("lmpc.horizon"), std::string::npos) << e;
  e = error_of("[lmpc]\nq_tension = [1, 2]\n");
  EXPECT_NE(e.find("lmpc.q_tension"), std::string::npos) << e;
  e = error_of("[lmpc]\nr_scale = -1\n");
  EXPECT_NE(e.find("lmpc.r_scale"), std::string::npos) << e;
  e = error_of("[lmpc]\nq_l1 = 5\n");  // an [lmpc_l1] key in [lmpc]
  EXPECT_NE(e.find("lmpc.q_l1"), std::string::npos) << e;
  e = error_of("[lmpc]\nu_min = 10\nu_max = 5\n");  // infeasible bounds, found by validate()
  EXPECT_NE(e.find("cfg.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("lmpc.u_min[1]"), std::string::npos) << e;  // 1-based, as the docs say
  EXPECT_NE(e.find("cfg.toml:2:"), std::string::npos) << e;    // the line of u_min
  e = error_of("[lmpc_l1]\nhorizon = \"nine\"\n");
  EXPECT_NE(e.find("lmpc_l1.horizon"), std::string::npos) << e;
  e = error_of("[pi]\nanti_windup = \"none\"\n", true);
  EXPECT_NE(e.find("pi.anti_windup"), std::string::npos) << e;
  e = error_of("[pi]\nkp = -2\n", true);
  EXPECT_NE(e.find("pi.kp"), std::string::npos) << e;
  e = error_of("[pi]\nkp = 1\nkpp = 2\n", true);
  EXPECT_NE(e.find("pi.kpp"), std::string::npos) << e;
  e = error_of("[pi\n", true);
  EXPECT_NE(e.find("cfg.toml:1"), std::string::npos) << e;
}

// ---- The shipped scenarios, read field by field --------------------------------------------------
//
// The oracle: each file read by toml++ directly (not r2r's reader) and the defaults as the docs'
// key tables state them (docs/baselines.md, docs/mppi.md, docs/scenarios.md), read as text.

// Number as text, for comparing a number from the file or the docs with a setting.
std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  return buf;
}
std::string nums(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ",") + num(x);
  return "[" + s + "]";
}

// The "default" column of the docs' table of `section`: key -> text (backticks and quotes removed).
std::map<std::string, std::string> documented_defaults(const std::string& section) {
  std::map<std::string, std::string> out;
  for (const char* doc : {"baselines.md", "mppi.md", "scenarios.md"}) {
    std::ifstream in(std::string(R2R_SOURCE_DIR) + "/docs/" + doc);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    const std::size_t open = text.find("<!-- keys:" + section + ":");
    if (open == std::string::npos) continue;
    std::istringstream rows(text.substr(text.find("-->\n", open) + 4));
    std::string row;
    std::getline(rows, row);
    std::getline(rows, row);  // header, rule
    while (std::getline(rows, row) && row.rfind("| `", 0) == 0) {
      std::vector<std::string> cells;
      for (std::size_t p = 1; p < row.size();) {
        const std::size_t q = row.find(" | ", p);
        cells.push_back(row.substr(p, (q == std::string::npos ? row.size() - 2 : q) - p));
        if (q == std::string::npos) break;
        p = q + 3;
      }
      auto strip = [](std::string c) {
        std::string o;
        for (char ch : c)
          if (ch != '`' && ch != '"' && ch != ' ') o += ch;
        return o;
      };
      if (cells.size() >= 3) out[strip(cells[0])] = strip(cells[2]);
    }
  }
  EXPECT_FALSE(out.empty()) << "no key table of [" << section << "] in docs/";
  return out;
}

// One scenario file as toml++ reads it, with the docs' defaults behind it.
struct Oracle {
  toml::table doc;
  std::map<std::string, std::map<std::string, std::string>> defaults;  // section -> key -> text
  int n = 0;

  const toml::node* node(const std::string& section, const std::string& key) const {
    const toml::table* t = doc[section].as_table();
    return t ? t->get(key) : nullptr;
  }
  bool has(const std::string& section, const std::string& key) const { return node(section, key) != nullptr; }
  const std::string& documented(const std::string& section, const std::string& key) {
    if (!defaults.count(section)) defaults[section] = documented_defaults(section);
    const auto it = defaults[section].find(key);
    if (it == defaults[section].end()) {
      ADD_FAILURE() << section << "." << key << " has no documented default";
      static const std::string none = "?";
      return none;
    }
    return it->second;
  }
  // The value the file gives (first of `sections` that has the key), else the documented default of
  // the first section, as text: numbers as num(), arrays as nums(), booleans and strings as written.
  std::string value(const std::vector<std::string>& sections, const std::string& key) {
    for (const std::string& s : sections)
      if (const toml::node* v = node(s, key)) {
        if (auto d = v->value<double>()) return num(*d);
        if (auto b = v->as_boolean()) return b->get() ? "true" : "false";
        if (auto str = v->as_string()) return str->get();
        if (const toml::array* a = v->as_array()) {
          std::vector<double> xs;
          for (const auto& e : *a) xs.push_back(e.value<double>().value_or(std::nan("")));
          return nums(xs);
        }
        ADD_FAILURE() << s << "." << key << ": unexpected TOML type";
      }
    const std::string d = documented(sections.front(), key);
    char* end = nullptr;
    const double x = std::strtod(d.c_str(), &end);
    return end != d.c_str() && *end == '\0' ? num(x) : d;
  }
  double number(const std::vector<std::string>& sections, const std::string& key) {
    return std::strtod(value(sections, key).c_str(), nullptr);
  }
  // A per-roller setting as the vector the readers keep: the file's array or number, else the default.
  std::string per_roller(const std::vector<std::string>& sections, const std::string& key) {
    const std::string v = value(sections, key);
    return v.front() == '[' ? v : "[" + v + "]";
  }
  // A documented default "[controller]'s (-50)": the number in the parentheses.
  static double in_parentheses(const std::string& text) {
    const std::size_t p = text.find('(');
    return p == std::string::npos ? std::nan("") : std::strtod(text.c_str() + p + 1, nullptr);
  }
};

// Every field of LmpcSettings (both variants) and PiSettings that the shipped scenarios set or leave
// at their defaults, from the reader (read_lmpc_settings / read_pi_settings) and, for what the factory
// adds ([quality] lmpc_exact, R from du_max), from make_controller.
TEST(BaselineConfig, ShippedScenariosReadWithDefaults) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(R2R_SOURCE_DIR) + "/scenarios")) {
    if (entry.path().extension() != ".toml") continue;
    ++files;
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    Oracle o{toml::parse_file(path), {}, 0};
    o.n = static_cast<int>(o.doc["line"]["n"].value<std::int64_t>().value_or(-1));
    const auto f = r2r::io::load_scenario(path);
    ASSERT_EQ(f.scenario.line.n(), o.n);
    const int n = o.n;

    // Q from [cost]: q_tension / q_velocity if given, else Bryson's weight / max^2.
    auto bryson = [&](const char* q, const char* w, const char* m) {
      if (o.has("cost", q)) return o.per_roller({"cost"}, q);
      return "[" + num(o.number({"cost"}, w) / std::pow(o.number({"cost"}, m), 2)) + "]";
    };
    const std::string qt = bryson("q_tension", "tension_weight", "tension_max");
    const std::string qv = bryson("q_velocity", "velocity_weight", "velocity_max");
    const double q11 = std::strtod(qt.c_str() + 1, nullptr);
    const double q_l1 = o.has("cost", "q_l1") ? o.number({"cost"}, "q_l1") : o.number({"cost"}, "q_l1_factor") * q11;
    // Every controller's limits: its section's, else [controller]'s, else the documented ones.
    auto limit = [&](const std::string& section, const char* key) {
      for (const std::string& s : {section, std::string("controller")})
        if (o.has(s, key)) return o.per_roller({s}, key);
      return nums({Oracle::in_parentheses(o.documented(section, key))});
    };

    for (const auto variant : {r2r::LmpcVariant::kQuadratic, r2r::LmpcVariant::kL1}) {
      const bool l1 = variant == r2r::LmpcVariant::kL1;
      SCOPED_TRACE(l1 ? "lmpc-l1" : "lmpc");
      const std::string sec = l1 ? "lmpc_l1" : "lmpc";
      const std::vector<std::string> secs = l1 ? std::vector<std::string>{"lmpc_l1", "lmpc"} : std::vector<std::string>{"lmpc"};
      const r2r::LmpcSettings s = r2r::io::read_lmpc_settings(f, variant);
      EXPECT_EQ(s.variant, variant);
      EXPECT_EQ(num(s.horizon), o.value(secs, "horizon"));
      std::vector<double> q_want;
      for (const std::string& part : {qt, qv})
        for (int i = 0; i < n; ++i) {
          const std::string one = part.find(',') == std::string::npos ? part : "";
          ASSERT_FALSE(one.empty()) << "per-span Q in a shipped file: extend this test";
          q_want.push_back(std::strtod(one.c_str() + 1, nullptr));
        }
      EXPECT_EQ(nums(s.q), nums(q_want));
      EXPECT_EQ(num(s.terminal_weight), o.value(secs, "terminal_weight"));
      EXPECT_EQ(num(s.r_weight), o.value(secs, "r_weight"));
      EXPECT_EQ(num(s.r_scale), o.value(secs, "r_scale"));
      EXPECT_EQ(nums(s.u_min), limit(sec, "u_min"));
      EXPECT_EQ(nums(s.u_max), limit(sec, "u_max"));
      EXPECT_EQ(s.warm_start ? "true" : "false", o.value(secs, "warm_start"));
      EXPECT_EQ(r2r::to_string(s.solver), o.value(secs, "solver"));
      EXPECT_EQ(num(s.sparse_qp.max_iter), o.value(secs, "sparse_qp_max_iter"));
      EXPECT_EQ(num(s.time_limit_s), o.value(secs, "time_limit_s"));
      EXPECT_EQ(num(s.qp.max_iter), o.value(secs, "qp_max_iter"));
      EXPECT_EQ(num(s.qp.feasibility_tol), o.value(secs, "qp_feasibility_tol"));
      if (l1) {
        EXPECT_EQ(num(s.q_l1), o.has("lmpc_l1", "q_l1") ? o.value({"lmpc_l1"}, "q_l1") : num(q_l1));
        EXPECT_EQ(num(s.l1_regularization), o.value({"lmpc_l1"}, "l1_regularization"));
      }
      // du_max: "b J / R" by default, i.e. the reader leaves it empty and the controller's
      // R_ii = r_scale r_weight / (b_i J_i / R_i)^2 (docs/baselines.md).
      const std::string du = o.documented(sec, "du_max");
      EXPECT_EQ(du.rfind("bJ/R", 0), 0u) << du;
      EXPECT_TRUE(s.du_max.empty());
      // Not in the key tables (lmpc.hpp): no dead zone, drive limits or exact criterion from the reader.
      EXPECT_EQ(s.l1_band, 0.0);
      EXPECT_TRUE(s.rate_limit.empty());
      EXPECT_FALSE(s.input_delay);
      EXPECT_EQ(s.limit_weight, 0.0);
      EXPECT_EQ(s.max_weight, 0.0);

      // What the factory adds.
      const auto c = r2r::io::make_controller(l1 ? "lmpc-l1" : "lmpc", f);
      const auto* lc = dynamic_cast<const r2r::LmpcController*>(c.get());
      ASSERT_NE(lc, nullptr);
      const auto line = [&](const char* key) { return o.number({"line"}, key); };  // one value for every roller here
      const double d = line("b") * line("J") / line("R");
      for (int i = 0; i < n; ++i) EXPECT_NEAR(lc->r_diag()[i], s.r_scale * s.r_weight / (d * d), 1e-9 * lc->r_diag()[i]) << i;
      const r2r::LmpcSettings& cs = lc->settings();
      const std::string criterion = o.value({"quality"}, "criterion");
      const bool exact = o.value({"quality"}, "lmpc_exact") == "true";
      // [quality] lmpc_exact (docs/where-mppi-wins.md): limits -> exact-penalty slacks weighted
      // 10 q_L1 of [cost] between t_min and t_max; max -> the epigraph weighted q_L1 N (H - 1 + w_H).
      const double cost_l1 = q_l1;
      EXPECT_EQ(num(cs.limit_weight), num(exact && criterion == "limits" ? 10 * cost_l1 : 0.0));
      if (exact && criterion == "limits") {
        EXPECT_EQ(num(cs.t_min), o.value({"quality"}, "t_min"));
        EXPECT_EQ(num(cs.t_max), o.value({"quality"}, "t_max"));
      }
      EXPECT_NEAR(cs.max_weight, exact && criterion == "max" ? cost_l1 * n * (s.horizon - 1 + s.terminal_weight) : 0.0,
                  1e-9 * cs.max_weight);
      const bool dead_zone = l1 && criterion == "band" && o.value({"quality"}, "lmpc_dead_zone") == "true";
      EXPECT_EQ(num(cs.l1_band), dead_zone ? o.value({"quality"}, "band") : num(0));
    }

    const r2r::PiSettings p = r2r::io::read_pi_settings(f);
    EXPECT_EQ(nums(p.kp), o.per_roller({"pi"}, "kp"));
    EXPECT_EQ(nums(p.ki), o.per_roller({"pi"}, "ki"));
    EXPECT_EQ(nums(p.kv), o.per_roller({"pi"}, "kv"));
    EXPECT_EQ(nums(p.u_min), limit("pi", "u_min"));
    EXPECT_EQ(nums(p.u_max), limit("pi", "u_max"));
    EXPECT_EQ(r2r::to_string(p.anti_windup), o.value({"pi"}, "anti_windup"));
    EXPECT_EQ(num(p.tracking_time), o.value({"pi"}, "tracking_time"));
    EXPECT_EQ(p.feed_forward ? "true" : "false", o.value({"pi"}, "feed_forward"));

    // [quality], which the factory reads for the LMPCs (and MPPI's cost).
    const r2r::QualitySettings qs = r2r::io::read_quality_settings(f);
    EXPECT_EQ(r2r::to_string(qs.criterion), o.value({"quality"}, "criterion"));
    for (const char* key : {"band", "t_min", "scale", "weight"}) {
      const double got = std::string(key) == "band" ? qs.band.width[0] : std::string(key) == "t_min" ? qs.t_min
                         : std::string(key) == "scale" ? qs.scale : qs.weight;
      EXPECT_EQ(num(got), o.value({"quality"}, key)) << key;
    }
    EXPECT_EQ(num(qs.p), o.value({"quality"}, "p"));
    if (o.has("quality", "t_max")) EXPECT_EQ(num(qs.t_max), o.value({"quality"}, "t_max"));
    else EXPECT_EQ(o.documented("quality", "t_max"), "none");
    EXPECT_EQ(qs.lmpc_dead_zone ? "true" : "false", o.value({"quality"}, "lmpc_dead_zone"));
    EXPECT_EQ(qs.lmpc_exact ? "true" : "false", o.value({"quality"}, "lmpc_exact"));
  }
  EXPECT_GE(files, 14);
}

}  // namespace

namespace {

// The one factory (io::make_controller) builds the baselines from the same sections.
TEST(BaselineConfig, FactoryBuildsTheBaselines) {
  const auto f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml");
  for (const std::string kind : {"lmpc", "lmpc-l1", "pi"}) {
    const auto c = r2r::io::make_controller(kind, f);
    ASSERT_NE(c, nullptr) << kind;
    EXPECT_EQ(c->name(), kind);
  }
  const auto c = r2r::io::make_controller("lmpc", r2r_test::with_flags(f, {{"r_scale", "2"}, {"horizon", "5"}}, "lmpc"));
  auto* l = dynamic_cast<r2r::LmpcController*>(c.get());
  ASSERT_NE(l, nullptr);
  EXPECT_EQ(l->settings().horizon, 5);
  EXPECT_EQ(l->settings().r_scale, 2.0);
  // The flags' rules refuse what the sections' readers would: r_scale > 0, horizon >= 2.
  EXPECT_THROW(r2r_test::with_flags(f, {{"r_scale", "-1"}}, "lmpc"), r2r::ConfigError);
  EXPECT_THROW(r2r_test::with_flags(f, {{"horizon", "1"}}, "lmpc-l1"), r2r::ConfigError);
  // lmpc-l1's horizon flag lands in [lmpc_l1].
  const auto l1 = r2r::io::make_controller("lmpc-l1", r2r_test::with_flags(f, {{"horizon", "6"}}, "lmpc-l1"));
  EXPECT_EQ(dynamic_cast<r2r::LmpcController&>(*l1).settings().horizon, 6);
}

}  // namespace

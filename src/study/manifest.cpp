// The study manifest (DIR/manifest.txt): what a run or shard computed, in a line-based text form
// whose numbers round-trip exactly (%.17g), so a merge reports byte for byte what one run reports.
#include <charconv>
#include <cerrno>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "r2r/error.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace {

constexpr const char* kMagic = "r2r-study-manifest";
constexpr int kVersion = 3;  ///< 2: torque activity and the line's max |e| (docs/metrics.md); 3: each run's quality
                              ///< criteria and wall time, each scenario's criterion and duration (the wins layout)
constexpr std::int64_t kMaxSeeds = 100000;    ///< as in suite files
constexpr std::int64_t kMaxShards = 100000;   ///< as --shard
constexpr std::int64_t kMaxSpans = 100000;

/// One list of a run's metric fields, used by the writer and the reader alike.
template <class F>
void span_fields(SpanMetrics& s, F&& f) {
  f(s.span); f(s.convergence_time); f(s.settled); f(s.max_deviation_pct); f(s.stepped); f(s.step);
  f(s.max_abs_deviation); f(s.iae); f(s.rms_deviation); f(s.time_outside_band); f(s.band_exits);
  f(s.effort_rms); f(s.effort_max); f(s.du_rms); f(s.torque_tv); f(s.du_max); f(s.torque_limit_steps);
}
template <class F>
void run_fields(RunMetrics& m, F&& f) {
  f(m.event_time); f(m.band); f(m.dt); f(m.window_steps); f(m.mean_convergence_time); f(m.mean_max_deviation_pct);
  f(m.mean_iae); f(m.mean_rms_deviation); f(m.mean_time_outside_band); f(m.mean_effort_rms); f(m.effort_max);
  f(m.unsettled_spans);
  ComputeTimeStats& c = m.compute;
  f(c.steps); f(c.mean); f(c.median); f(c.p99); f(c.max); f(c.deadline); f(c.deadline_misses); f(c.miss_fraction);
  f(c.non_ok_status);
  // Version 2 (appended, so that readers of the first fields, e.g. scripts/plot_scaling.py, keep them):
  f(m.max_abs_deviation); f(m.mean_torque_tv); f(m.du_max); f(m.torque_limit_steps);
}
/// Version 3: after the run's metrics and spans (so that the fields above keep their places).
template <class F>
void record_fields(RunRecord& r, F&& f) {
  f(r.wall_time_s); f(r.quality.band_steps); f(r.quality.limit_violations); f(r.quality.final_offset);
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\\') o += "\\\\";
    else if (c == '\t') o += "\\t";
    else if (c == '\n') o += "\\n";
    else if (c == '\r') o += "\\r";
    else o += c;
  }
  return o;
}
std::string unescape(const std::string& s) {
  std::string o;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\' || i + 1 == s.size()) { o += s[i]; continue; }
    const char c = s[++i];
    o += c == 't' ? '\t' : c == 'n' ? '\n' : c == 'r' ? '\r' : c;
  }
  return o;
}

/// A scenario or row name: becomes part of a file name, so the same rule as in suite files.
std::string name(const std::string& field, const std::string& where) {
  const std::string v = unescape(field);
  if (const std::string rule = io::file_component_rule(v); !rule.empty())
    throw ConfigError(where + ": name " + check::quote(v, 64) + ": " + rule);
  return v;
}

struct Writer {
  std::ostringstream os;
  void operator()(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    os << '\t' << b;
  }
  void operator()(int v) { os << '\t' << v; }
  void operator()(long v) { os << '\t' << v; }
  void operator()(bool v) { os << '\t' << (v ? 1 : 0); }
};

class Reader {
 public:
  Reader(std::vector<std::string> tok, std::size_t pos, const std::string& where)
      : tok_(std::move(tok)), pos_(pos), where_(where) {}
  const std::string& next() {
    if (pos_ >= tok_.size()) throw ConfigError(where_ + ": truncated line");
    return tok_[pos_++];
  }
  void operator()(double& v) {
    const std::string& s = next();
    errno = 0;
    char* end = nullptr;
    v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') throw ConfigError(where_ + ": " + check::quote(s, 40) + " is not a number");
  }
  // Integers are read exactly (64 bits, no wrap, no narrowing) and range-checked by field.
  void operator()(int& v) { v = static_cast<int>(integer(0, INT_MAX)); }  // counts
  void operator()(long& v) { v = static_cast<long>(integer(0, LONG_MAX)); }
  void operator()(bool& v) { v = integer(0, 1) != 0; }
  std::int64_t integer(std::int64_t lo, std::int64_t hi) {
    const std::string& s = next();
    std::int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec == std::errc::invalid_argument || r.ptr != s.data() + s.size())
      throw ConfigError(where_ + ": " + check::quote(s, 40) + " is not an integer");
    if (r.ec == std::errc::result_out_of_range || v < lo || v > hi)
      throw ConfigError(where_ + ": " + check::quote(s, 40) + " must be an integer in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    return v;
  }
  std::uint64_t seed(std::uint64_t hi) {
    const std::string& s = next();
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || s[0] == '-' || r.ec != std::errc() || r.ptr != s.data() + s.size() || v < 1 || v > hi)
      throw ConfigError(where_ + ": run: seed " + check::quote(s, 40) + " must be in [1, " + std::to_string(hi) +
                        "] (the manifest's seeds)");
    return v;
  }
  bool done() const { return pos_ == tok_.size(); }

 private:
  std::vector<std::string> tok_;
  std::size_t pos_;
  std::string where_;
};

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> t;
  std::size_t a = 0;
  for (;;) {
    const std::size_t b = line.find('\t', a);
    t.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) return t;
    a = b + 1;
  }
}

}  // namespace

std::string manifest_text(const StudyManifest& m) {
  std::ostringstream os;
  os << kMagic << '\t' << kVersion << '\n'
     << "suite\t" << escape(m.suite) << "\ntitle\t" << escape(m.title) << "\nlayout\t" << m.layout << "\nplots\t"
     << m.plots << "\nbaseline\t" << escape(m.baseline) << "\nfingerprint\t" << m.fingerprint << "\nseeds\t" << m.seeds
     << "\nshard\t" << m.shard.index << '\t' << m.shard.count << "\njobs\t" << m.total_jobs << '\n';
  for (const auto& s : m.scenarios) {
    Writer w;
    w(s.duration);
    os << "scenario\t" << escape(s.name) << '\t' << escape(s.criterion) << w.os.str() << '\n';
  }
  for (const auto& r : m.rows)
    os << "row\t" << escape(r.label) << '\t' << escape(r.paper_row) << '\t' << escape(r.match_amplitude) << '\t'
       << escape(r.description) << '\n';
  for (const auto& c : m.calibrations) {
    Writer w;
    w(c.r_scale); w(c.target_amplitude); w(c.matched_amplitude);
    os << "calibration\t" << escape(c.scenario) << '\t' << escape(c.row) << w.os.str() << '\n';
  }
  for (const auto& r : m.runs) {
    Writer w;
    RunMetrics met = r.metrics;
    run_fields(met, w);
    w(static_cast<int>(met.spans.size()));
    for (auto& s : met.spans) span_fields(s, w);
    RunRecord rec = r;
    record_fields(rec, w);
    os << "run\t" << escape(r.scenario) << '\t' << escape(r.row) << '\t' << r.seed << '\t' << (r.diverged ? 1 : 0)
       << w.os.str() << '\n';
  }
  os << "end\n";
  return os.str();
}

StudyManifest parse_manifest(const std::string& text, const std::string& path) {
  StudyManifest m;
  const std::string file = check::printable(path);
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool ended = false;
  std::set<std::string> header_seen;  // keys that appear once
  std::set<std::tuple<std::string, std::string, std::uint64_t>> run_keys;
  std::set<std::pair<std::string, std::string>> cal_keys;
  std::map<std::string, std::size_t> scenario_index, row_index;
  auto in_lists = [&](const std::string& where, const std::string& what, const std::string& sc, const std::string& row) {
    if (!scenario_index.count(sc))
      throw ConfigError(where + ": " + what + ": scenario " + check::quote(sc, 64) + " is not in the manifest's scenarios");
    if (!row_index.count(row))
      throw ConfigError(where + ": " + what + ": row " + check::quote(row, 64) + " is not in the manifest's rows");
  };
  while (std::getline(in, line)) {
    ++lineno;
    const std::string where = file + ":" + std::to_string(lineno);
    if (ended) throw ConfigError(where + ": text after \"end\"");
    const std::vector<std::string> t = split_tabs(line);
    const std::string& key = t[0];
    auto need = [&](std::size_t n) {
      if (t.size() != n) throw ConfigError(where + ": " + key + ": expected " + std::to_string(n - 1) + " fields");
    };
    auto once = [&] {
      if (!header_seen.insert(key).second) throw ConfigError(where + ": " + key + ": given twice");
    };
    auto before_runs = [&] {
      if (!m.runs.empty() || !m.calibrations.empty())
        throw ConfigError(where + ": " + key + ": must come before the calibration and run lines");
    };
    if (lineno == 1) {
      if (t.size() != 2 || key != kMagic || t[1] != std::to_string(kVersion))
        throw ConfigError(where + ": not a study manifest (version " + std::to_string(kVersion) + ")");
      continue;
    }
    if (key == "suite") { need(2); once(); m.suite = unescape(t[1]); }
    else if (key == "title") { need(2); once(); m.title = unescape(t[1]); }
    else if (key == "layout") {
      need(2); once(); m.layout = t[1];
      if (m.layout != "plain" && m.layout != "paper" && m.layout != "wins")
        throw ConfigError(where + ": layout: must be plain, paper or wins");
    } else if (key == "plots") {
      need(2); once(); m.plots = t[1];
      if (m.plots != "none" && m.plots != "paper") throw ConfigError(where + ": plots: must be none or paper");
    }
    else if (key == "baseline") { need(2); once(); m.baseline = unescape(t[1]); }
    else if (key == "fingerprint") { need(2); once(); m.fingerprint = t[1]; }
    else if (key == "seeds") {
      need(2); once();
      Reader r(t, 1, where + ": seeds");
      m.seeds = static_cast<int>(r.integer(1, kMaxSeeds));
    } else if (key == "shard") {
      need(3); once();
      Reader r(t, 1, where + ": shard");
      m.shard.index = static_cast<int>(r.integer(1, kMaxShards));
      m.shard.count = static_cast<int>(r.integer(1, kMaxShards));
      if (m.shard.index > m.shard.count) throw ConfigError(where + ": shard: must be I N with 1 <= I <= N");
    } else if (key == "jobs") {
      need(2); once();
      Reader r(t, 1, where + ": jobs");
      m.total_jobs = static_cast<std::size_t>(r.integer(0, INT64_MAX));
    } else if (key == "scenario") {
      need(4); before_runs();
      ManifestScenario sc{name(t[1], where), unescape(t[2])};
      Reader r(t, 3, where + ": scenario");
      r(sc.duration);
      m.scenarios.push_back(sc);
      if (!scenario_index.emplace(sc.name, m.scenarios.size() - 1).second)
        throw ConfigError(where + ": scenario " + check::quote(sc.name, 64) + ": given twice");
    } else if (key == "row") {
      need(5); before_runs();
      m.rows.push_back({name(t[1], where), unescape(t[4]), unescape(t[2]), unescape(t[3])});
      if (!row_index.emplace(m.rows.back().label, m.rows.size() - 1).second)
        throw ConfigError(where + ": row " + check::quote(m.rows.back().label, 64) + ": given twice");
    } else if (key == "calibration") {
      need(6);
      Calibration c{name(t[1], where), name(t[2], where)};
      in_lists(where, "calibration", c.scenario, c.row);
      if (!cal_keys.emplace(c.scenario, c.row).second) throw ConfigError(where + ": calibration: given twice");
      Reader r(t, 3, where + ": calibration");
      r(c.r_scale); r(c.target_amplitude); r(c.matched_amplitude);
      m.calibrations.push_back(c);
    } else if (key == "run") {
      if (t.size() < 5) throw ConfigError(where + ": run: truncated line");
      if (!header_seen.count("seeds") || !header_seen.count("shard"))
        throw ConfigError(where + ": run: must come after the seeds and shard lines");
      RunRecord rec;
      rec.scenario = name(t[1], where);
      rec.row = name(t[2], where);
      in_lists(where, "run", rec.scenario, rec.row);
      Reader r(t, 3, where);
      rec.seed = r.seed(static_cast<std::uint64_t>(m.seeds));
      if (!run_keys.emplace(rec.scenario, rec.row, rec.seed).second)
        throw ConfigError(where + ": run: " + run_file_name(rec.scenario, rec.row, rec.seed) + " is given twice");
      // The job's index in the study (scenario, row, seed order) decides its shard (round-robin).
      const std::uint64_t job =
          (scenario_index[rec.scenario] * m.rows.size() + row_index[rec.row]) * static_cast<std::uint64_t>(m.seeds) +
          (rec.seed - 1);
      if (job % static_cast<std::uint64_t>(m.shard.count) != static_cast<std::uint64_t>(m.shard.index - 1))
        throw ConfigError(where + ": run: " + run_file_name(rec.scenario, rec.row, rec.seed) + " is not a job of shard " +
                          std::to_string(m.shard.index) + "/" + std::to_string(m.shard.count));
      rec.diverged = r.integer(0, 1) != 0;
      run_fields(rec.metrics, r);
      int nspans = 0;
      r(nspans);
      if (nspans > kMaxSpans) throw ConfigError(where + ": run: bad span count");
      rec.metrics.spans.resize(static_cast<std::size_t>(nspans));
      for (auto& s : rec.metrics.spans) span_fields(s, r);
      record_fields(rec, r);
      if (!r.done()) throw ConfigError(where + ": run: extra fields");
      m.runs.push_back(std::move(rec));
    } else if (key == "end") { need(1); ended = true; }
    else throw ConfigError(where + ": unknown entry " + check::quote(key, 40));
  }
  if (!ended) throw ConfigError(file + ": incomplete manifest (no \"end\" line: the run was interrupted?)");
  for (const char* k : {"suite", "title", "layout", "plots", "baseline", "fingerprint", "seeds", "shard", "jobs"})
    if (!header_seen.count(k)) throw ConfigError(file + ": " + k + ": missing");
  if (m.scenarios.empty() || m.rows.empty()) throw ConfigError(file + ": needs at least one scenario and one row line");
  const std::uint64_t jobs = m.scenarios.size() * m.rows.size() * static_cast<std::uint64_t>(m.seeds);
  if (m.total_jobs != jobs)
    throw ConfigError(file + ": jobs: " + std::to_string(m.total_jobs) + " is not scenarios x rows x seeds = " +
                      std::to_string(jobs));
  // This shard's share of the jobs, every one of them.
  const std::uint64_t n = static_cast<std::uint64_t>(m.shard.count), i = static_cast<std::uint64_t>(m.shard.index - 1);
  const std::uint64_t own = jobs > i ? (jobs - i + n - 1) / n : 0;
  if (m.runs.size() != own)
    throw ConfigError(file + ": holds " + std::to_string(m.runs.size()) + " runs, shard " + std::to_string(m.shard.index) +
                      "/" + std::to_string(m.shard.count) + " of " + std::to_string(jobs) + " jobs has " +
                      std::to_string(own));
  return m;
}

}  // namespace r2r::study

// The study manifest (DIR/manifest.txt): what a run or shard computed, in a line-based text form
// whose numbers round-trip exactly (%.17g), so a merge reports byte for byte what one run reports.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "r2r/error.hpp"
#include "study.hpp"

namespace r2r::app {

namespace {

constexpr const char* kMagic = "r2r-study-manifest";
constexpr int kVersion = 1;

/// One list of a run's metric fields, used by the writer and the reader alike.
template <class F>
void span_fields(SpanMetrics& s, F&& f) {
  f(s.span); f(s.convergence_time); f(s.settled); f(s.max_deviation_pct); f(s.stepped); f(s.step);
  f(s.max_abs_deviation); f(s.iae); f(s.rms_deviation); f(s.time_outside_band); f(s.band_exits);
  f(s.effort_rms); f(s.effort_max); f(s.du_rms);
}
template <class F>
void run_fields(RunMetrics& m, F&& f) {
  f(m.event_time); f(m.band); f(m.dt); f(m.window_steps); f(m.mean_convergence_time); f(m.mean_max_deviation_pct);
  f(m.mean_iae); f(m.mean_rms_deviation); f(m.mean_time_outside_band); f(m.mean_effort_rms); f(m.effort_max);
  f(m.unsettled_spans);
  ComputeTimeStats& c = m.compute;
  f(c.steps); f(c.mean); f(c.median); f(c.p99); f(c.max); f(c.deadline); f(c.deadline_misses); f(c.miss_fraction);
  f(c.non_ok_status);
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
    throw ConfigError(where + ": name \"" + v.substr(0, 64) + "\": " + rule);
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
    if (s.empty() || *end != '\0') throw ConfigError(where_ + ": \"" + s.substr(0, 40) + "\" is not a number");
  }
  void operator()(int& v) { v = static_cast<int>(integer()); }
  void operator()(bool& v) { v = integer() != 0; }
  long long integer() {
    const std::string& s = next();
    char* end = nullptr;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0') throw ConfigError(where_ + ": \"" + s.substr(0, 40) + "\" is not an integer");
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
  for (const auto& s : m.scenarios) os << "scenario\t" << escape(s) << '\n';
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
    os << "run\t" << escape(r.scenario) << '\t' << escape(r.row) << '\t' << r.seed << '\t' << (r.diverged ? 1 : 0)
       << w.os.str() << '\n';
  }
  os << "end\n";
  return os.str();
}

StudyManifest parse_manifest(const std::string& text, const std::string& path) {
  StudyManifest m;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool ended = false;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string where = path + ":" + std::to_string(lineno);
    if (ended) throw ConfigError(where + ": text after \"end\"");
    const std::vector<std::string> t = split_tabs(line);
    const std::string& key = t[0];
    auto need = [&](std::size_t n) {
      if (t.size() != n) throw ConfigError(where + ": " + key + ": expected " + std::to_string(n - 1) + " fields");
    };
    if (lineno == 1) {
      if (t.size() != 2 || key != kMagic || t[1] != std::to_string(kVersion))
        throw ConfigError(where + ": not a study manifest (version " + std::to_string(kVersion) + ")");
      continue;
    }
    if (key == "suite") { need(2); m.suite = unescape(t[1]); }
    else if (key == "title") { need(2); m.title = unescape(t[1]); }
    else if (key == "layout") { need(2); m.layout = t[1]; }
    else if (key == "plots") { need(2); m.plots = t[1]; }
    else if (key == "baseline") { need(2); m.baseline = unescape(t[1]); }
    else if (key == "fingerprint") { need(2); m.fingerprint = t[1]; }
    else if (key == "seeds") { need(2); Reader r(t, 1, where); m.seeds = static_cast<int>(r.integer()); }
    else if (key == "shard") {
      need(3);
      Reader r(t, 1, where);
      m.shard.index = static_cast<int>(r.integer());
      m.shard.count = static_cast<int>(r.integer());
      if (m.shard.count < 1 || m.shard.index < 1 || m.shard.index > m.shard.count)
        throw ConfigError(where + ": shard: must be I N with 1 <= I <= N");
    } else if (key == "jobs") { need(2); Reader r(t, 1, where); m.total_jobs = static_cast<std::size_t>(r.integer()); }
    else if (key == "scenario") { need(2); m.scenarios.push_back(name(t[1], where)); }
    else if (key == "row") { need(5); m.rows.push_back({name(t[1], where), unescape(t[4]), unescape(t[2]), unescape(t[3])}); }
    else if (key == "calibration") {
      need(6);
      Calibration c{name(t[1], where), name(t[2], where)};
      Reader r(t, 3, where);
      r(c.r_scale); r(c.target_amplitude); r(c.matched_amplitude);
      m.calibrations.push_back(c);
    } else if (key == "run") {
      if (t.size() < 5) throw ConfigError(where + ": run: truncated line");
      RunRecord rec;
      rec.scenario = name(t[1], where);
      rec.row = name(t[2], where);
      Reader r(t, 3, where);
      rec.seed = static_cast<std::uint64_t>(r.integer());
      rec.diverged = r.integer() != 0;
      run_fields(rec.metrics, r);
      int nspans = 0;
      r(nspans);
      if (nspans < 0 || nspans > 100000) throw ConfigError(where + ": run: bad span count");
      rec.metrics.spans.resize(static_cast<std::size_t>(nspans));
      for (auto& s : rec.metrics.spans) span_fields(s, r);
      if (!r.done()) throw ConfigError(where + ": run: extra fields");
      m.runs.push_back(std::move(rec));
    } else if (key == "end") { need(1); ended = true; }
    else throw ConfigError(where + ": unknown entry \"" + key.substr(0, 40) + "\"");
  }
  if (!ended) throw ConfigError(path + ": incomplete manifest (no \"end\" line: the run was interrupted?)");
  return m;
}

}  // namespace r2r::app

// `r2r merge`: combines the shard outputs of one study into the output one unsharded run writes.
#include <algorithm>
#include <cstring>
#include <tuple>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "r2r/error.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace fs = std::filesystem;

namespace {

/// Largest manifest read [bytes]: 1 GiB (a run line is ~0.5 KiB + ~0.3 KiB per span).
constexpr std::size_t kMaxManifestBytes = std::size_t{1} << 30;

struct Part {
  StudyManifest m;
  std::string file;  ///< DIR/manifest.txt, printable
  std::vector<std::pair<int, std::string>> header;  ///< (line number, text) of the study's header lines
};

/// The header lines every shard of one study has byte for byte (all but magic, shard, calibrations, runs).
std::vector<std::pair<int, std::string>> header_lines(const std::string& text) {
  std::vector<std::pair<int, std::string>> h;
  std::istringstream in(text);
  int n = 0;
  for (std::string l; std::getline(in, l);) {
    ++n;
    const std::string key = l.substr(0, l.find('\t'));
    if (n == 1 || key == "shard" || key == "calibration" || key == "run" || key == "end") continue;
    h.emplace_back(n, l);
  }
  return h;
}

Part read_manifest(const std::string& dir) {
  const fs::path p = fs::path(dir) / kManifestName;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(p, ec)))
    throw ConfigError(check::printable(dir) + ": no " + std::string(kManifestName) + " (not the output of r2r study/paper)");
  // The scenario reader's rules: a regular file (a device or FIFO is refused, never read or waited
  // on), at most kMaxManifestBytes.
  const std::string text = io::read_input_file(p.string(), kMaxManifestBytes, "study manifest", -1, true);
  Part part{parse_manifest(text, p.string()), check::printable(p.string()), header_lines(text)};
  return part;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

StudyResult merge_studies(const std::vector<std::string>& dirs, const std::string& out, bool no_plots,
                          const std::string& plot_script, bool quiet) {
  if (dirs.empty()) throw ConfigError("merge: needs at least one shard directory");
  std::vector<Part> read;
  std::error_code ec;
  for (const auto& d : dirs) {
    if (fs::exists(out, ec) && fs::equivalent(d, out, ec))
      throw ConfigError("--out " + check::quote(out) + ": is one of the shard directories; merge into a new directory");
    read.push_back(read_manifest(d));
  }
  // Every shard against the first: the same header line for line (suite, title, layout, plots,
  // baseline, fingerprint, seeds, jobs, scenarios, rows), the same split.
  const Part& head = read.front();
  for (std::size_t k = 1; k < read.size(); ++k) {
    const Part& q = read[k];
    const std::size_t n = std::max(q.header.size(), head.header.size());
    for (std::size_t i = 0; i < n; ++i) {
      if (i < q.header.size() && i < head.header.size() && q.header[i].second == head.header[i].second) continue;
      if (i >= q.header.size())
        throw ConfigError(q.file + ": lacks the header line " + head.file + ":" + std::to_string(head.header[i].first) +
                          " (" + check::quote(head.header[i].second, 60) + "); shards of one study have the same header");
      const std::string key = q.header[i].second.substr(0, q.header[i].second.find('\t'));
      throw ConfigError(q.file + ":" + std::to_string(q.header[i].first) + ": " + key + ": differs from " +
                        (i < head.header.size() ? head.file + ":" + std::to_string(head.header[i].first)
                                                : head.file + " (which has no such line)") +
                        "; shards of one study have the same header");
    }
  }
  std::vector<StudyManifest> parts;
  for (auto& q : read) parts.push_back(std::move(q.m));
  const StudyManifest& first = parts.front();
  std::vector<int> seen(static_cast<std::size_t>(first.shard.count), -1);
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const StudyManifest& p = parts[k];
    if (p.shard.count != first.shard.count)
      throw ConfigError(check::printable(dirs[k]) + ": shard " + std::to_string(p.shard.index) + "/" + std::to_string(p.shard.count) +
                        " does not match " + check::printable(dirs[0]) + "'s split into " + std::to_string(first.shard.count));
    int& s = seen[static_cast<std::size_t>(p.shard.index - 1)];
    if (s >= 0)
      throw ConfigError(check::printable(dirs[k]) + ": shard " + std::to_string(p.shard.index) + "/" + std::to_string(p.shard.count) +
                        " is given twice (also " + check::printable(dirs[static_cast<std::size_t>(s)]) + ")");
    s = static_cast<int>(k);
  }
  for (std::size_t i = 0; i < seen.size(); ++i)
    if (seen[i] < 0)
      throw ConfigError("merge: shard " + std::to_string(i + 1) + "/" + std::to_string(seen.size()) + " is missing");

  StudyManifest m = first;
  m.shard = io::Shard{};
  m.runs.clear();
  m.calibrations.clear();
  auto index_of = [](const std::vector<std::string>& v, const std::string& s) {
    return static_cast<std::size_t>(std::find(v.begin(), v.end(), s) - v.begin());
  };
  std::vector<std::string> labels, scenarios;
  for (const auto& r : m.rows) labels.push_back(r.label);
  for (const auto& sc : m.scenarios) scenarios.push_back(sc.name);
  std::map<std::tuple<std::size_t, std::size_t, std::uint64_t>, std::pair<RunRecord, std::size_t>> runs;
  std::map<std::pair<std::size_t, std::size_t>, Calibration> cals;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    for (auto& r : parts[k].runs) {
      const auto key = std::make_tuple(index_of(scenarios, r.scenario), index_of(labels, r.row), r.seed);
      if (!runs.emplace(key, std::make_pair(r, k)).second)
        throw ConfigError(check::printable(dirs[k]) + ": run " + run_file_name(r.scenario, r.row, r.seed) + " is in two shards");
    }
    for (const auto& c : parts[k].calibrations) {
      const auto key = std::make_pair(index_of(scenarios, c.scenario), index_of(labels, c.row));
      const auto [it, fresh] = cals.emplace(key, c);
      if (!fresh && !(same_bits(it->second.r_scale, c.r_scale) && same_bits(it->second.target_amplitude, c.target_amplitude) &&
                      same_bits(it->second.matched_amplitude, c.matched_amplitude)))
        throw ConfigError(check::printable(dirs[k]) + ": calibration of " + c.row + " on " + c.scenario +
                          " differs from another shard's (the shards did not run the same build or inputs)");
    }
  }
  if (runs.size() != m.total_jobs)
    throw ConfigError("merge: the shards hold " + std::to_string(runs.size()) + " runs, the study has " +
                      std::to_string(m.total_jobs));
  for (auto& [key, c] : cals) m.calibrations.push_back(c);

  StagingDir stage(out);
  const fs::path runs_dir = fs::path(stage.path()) / "runs";
  fs::create_directories(runs_dir);
  for (auto& [key, rec] : runs) {
    const std::string name = run_file_name(rec.first.scenario, rec.first.row, rec.first.seed);
    const fs::path src = fs::path(dirs[rec.second]) / "runs" / name;
    if (!fs::is_regular_file(src, ec)) throw ConfigError(src.string() + ": missing (listed in the shard's manifest)");
    fs::copy_file(src, runs_dir / name);
    m.runs.push_back(std::move(rec.first));
  }
  std::vector<std::string> figures;
  io::write_file_atomic((fs::path(stage.path()) / kManifestName).string(), manifest_text(m));
  io::write_file_atomic((fs::path(stage.path()) / "summary.csv").string(), summary_csv(m));
  const std::string md = tables_md(m);
  io::write_file_atomic((fs::path(stage.path()) / "tables.md").string(), md);
  if (!quiet) {
    std::cout << md;
    std::cout.flush();
  }
  if (m.plots == "paper" && !no_plots) figures = plot_study(stage.path(), plot_script);
  stage.commit();
  StudyResult result{out, io::Shard{}, m.runs.size(), m.total_jobs, figures, 0.0};
  if (quiet) return result;
  for (const auto& f : figures) std::cout << "wrote " << (fs::path(out) / f).string() << "\n";
  std::cout << "merged " << parts.size() << " shards (" << m.runs.size() << " runs) into " << out << "\n";
  return result;
}

}  // namespace r2r::study

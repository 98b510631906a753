#pragma once
// The tolerance band around each span's tension set-point (docs/metrics.md, "The band"): one
// definition for the convergence time, the time outside the band, the band criterion's metric and
// its MPPI cost term. Half-width w_i [N] per span, or w_i % of |T_ref,i| at each instant.
// A scenario's band is [quality] band (1 value or N) and band_unit ("N" or "%"); `r2r run --band`
// and `r2r wins --band` override it.
#include <string>
#include <string_view>
#include <vector>

namespace r2r {

struct ToleranceBand {
  std::vector<double> width{0.5};  ///< half-width per span: 1 entry (every span) or N
  bool percent = false;            ///< width in % of |T_ref,i| (else [N])

  /// Half-width [N] of span i (0-based) at set-point t_ref [N].
  double half_width(int i, double t_ref) const {
    const double w = width.size() == 1 ? width[0] : width[static_cast<std::size_t>(i)];
    return percent ? 0.01 * w * (t_ref < 0.0 ? -t_ref : t_ref) : w;
  }
  /// |e| > half_width(i, t_ref): the span is outside the band.
  bool outside(int i, double e, double t_ref) const { return (e < 0.0 ? -e : e) > half_width(i, t_ref); }
  /// One width in N for every span (the paper's +/-0.5 N form).
  bool uniform_newtons() const;
  /// "+/-0.5 N", "+/-2 % of T_ref", "+/-[0.5, 1, 1] N".
  std::string text() const;
  /// Throws ConfigError naming `field` ("quality.band", "--band") and the rule: 1 or n entries
  /// (n = 0: any count), each finite and >= 0 ([N]) or in [0, 100] (%).
  void validate(std::string_view field, int n) const;
};

/// Parses a band as a flag gives it: "0.5", "2%", "0.5,1,1" or "1,2,2%" (a trailing % makes every
/// entry a percentage). Throws ConfigError naming `field` and the rule.
ToleranceBand parse_band(std::string_view text, std::string_view field);

}  // namespace r2r

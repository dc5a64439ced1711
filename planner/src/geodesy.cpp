#include "skylane/planner/geodesy.hpp"

#include <GeographicLib/Geodesic.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace skylane::planner::geo {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180;
constexpr double kRadToDeg = 180 / std::numbers::pi;
// Vincenty's tolerance on lambda / sigma, radians (~6 um on the Earth).
constexpr double kVincentyTol_rad = 1e-12;
// Inverse: Vincenty's truncated series leave an error in lambda whose effect on the azimuths is
// about 3e-3 deg m / m12 (m12 the reduced length, ~ b sin(sigma) there): measured on
// GeodTest-short's nearly antipodal block. Within this arc of the antipode (m12 < ~66 km) the
// azimuths can miss 1e-7 deg, so the answer is not accepted.
constexpr double kVincentyMinAntipodalGap_rad = 0.6 * std::numbers::pi / 180;
// Direct: the end azimuth moves by dalpha2/dsigma = sin(alpha) sin(beta2) / cos^2(beta2) per unit
// of sigma; Vincenty's sigma is good to ~4e-13 rad (measured), so above this sensitivity (end
// points within ~a few km of a pole on a non-meridional line) azi2 can miss 1e-7 deg.
constexpr double kVincentyMaxAzi2Sensitivity = 1745;

struct SinCos {
  double s, c;
};

// sin and cos of an angle in degrees, reduced exactly by quadrants first (as GeographicLib's
// sincosd) so that 90, 180, ... give exact 0 and +-1: poles and the antimeridian are then exact.
SinCos sincosd(double x_deg) {
  int q = 0;
  double r = std::remquo(x_deg, 90.0, &q);  // r in [-45, 45]
  r *= kDegToRad;
  double s = std::sin(r), c = std::cos(r);
  switch (static_cast<unsigned>(q) & 3U) {
    case 0U:
      return {s, c};
    case 1U:
      return {c, -s};
    case 2U:
      return {-s, -c};
    default:
      return {-c, s};
  }
}

// sin and cos of a latitude in [-90, 90] degrees: no reduction is needed, only the poles are made
// exact (cos(pi/2) would give 6e-17 rather than 0). Much cheaper than sincosd (no remquo),
// which matters for the Haversine and the bound, called in the A* inner loop.
SinCos sincos_lat(double lat_deg) {
  double r = lat_deg * kDegToRad;
  return {std::sin(r), std::abs(lat_deg) == 90 ? 0.0 : std::cos(r)};
}

// Longitude difference lon2 - lon1 reduced to [-180, 180] degrees; exact when the inputs are
// within 360 of each other.
double ang_diff_deg(double lon1_deg, double lon2_deg) {
  return std::remainder(lon2_deg - lon1_deg, 360.0);
}

double norm_deg(double x_deg) {
  double r = std::remainder(x_deg, 360.0);
  return r == -180 ? 180 : r;
}

double atan2d(double y, double x) { return std::atan2(y, x) * kRadToDeg; }

// sqrt(x^2 + y^2) for arguments of order 1 (sines and cosines): no overflow to guard against,
// and several times cheaper than std::hypot.
double norm2(double x, double y) { return std::sqrt(x * x + y * y); }

// Reduced latitude beta, tan(beta) = (1 - f) tan(lat), as (sin, cos); cos >= 0. Written without
// tan so the poles are exact.
SinCos reduced(const SinCos& lat, double one_minus_f) {
  double s = one_minus_f * lat.s;
  double h = norm2(s, lat.c);
  return {s / h, lat.c / h};
}

// Calls fn with GeographicLib's Geodesic for `e`: the library's static WGS84 instance when it
// applies (no set-up cost), otherwise one built for this call (~1 us of coefficient set-up).
template <class Fn>
void with_geodesic(const Ellipsoid& e, Fn&& fn) {
  if (e.a_m == kWgs84.a_m && e.f == kWgs84.f) {
    fn(GeographicLib::Geodesic::WGS84());
  } else {
    fn(GeographicLib::Geodesic(e.a_m, e.f));
  }
}

// Vincenty's A and B series in u^2 = e'^2 cos^2(alpha) (Vincenty 1975, eqs. 3 and 4).
double vincenty_a(double u2) {
  return 1 + u2 / 16384 * (4096 + u2 * (-768 + u2 * (320 - 175 * u2)));
}
double vincenty_b(double u2) { return u2 / 1024 * (256 + u2 * (-128 + u2 * (74 - 47 * u2))); }

// Delta sigma (Vincenty 1975, eq. 6).
double vincenty_delta_sigma(double b, double sin_sigma, double cos_sigma, double cos_2sm) {
  double c2 = cos_2sm * cos_2sm;
  return b * sin_sigma *
         (cos_2sm + b / 4 *
                        (cos_sigma * (-1 + 2 * c2) -
                         b / 6 * cos_2sm * (-3 + 4 * sin_sigma * sin_sigma) * (-3 + 4 * c2)));
}

// The longitude correction L = lambda - (1 - C) f sin(alpha) (...) (Vincenty 1975, eqs. 10-11).
double vincenty_lambda_correction(double f, double sin_alpha, double cos2_alpha, double sigma,
                                  double sin_sigma, double cos_sigma, double cos_2sm) {
  double c = f / 16 * cos2_alpha * (4 + f * (4 - 3 * cos2_alpha));
  return (1 - c) * f * sin_alpha *
         (sigma + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1 + 2 * cos_2sm * cos_2sm)));
}

}  // namespace

const char* to_string(GeoMethod m) {
  switch (m) {
    case GeoMethod::kHaversine:
      return "haversine";
    case GeoMethod::kVincenty:
      return "vincenty";
    case GeoMethod::kKarney:
      return "karney";
  }
  return "unknown";
}

// ---- Sphere ------------------------------------------------------------------------------------

double haversine_m(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                   double radius_m) {
  double dlat = std::sin((lat2_deg - lat1_deg) * (kDegToRad / 2));
  double dlon = std::sin(ang_diff_deg(lon1_deg, lon2_deg) * (kDegToRad / 2));
  double h = dlat * dlat + sincos_lat(lat1_deg).c * sincos_lat(lat2_deg).c * dlon * dlon;
  return 2 * radius_m * std::asin(std::sqrt(std::min(h, 1.0)));
}

double initial_bearing_deg(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg) {
  SinCos p1 = sincosd(lat1_deg), p2 = sincosd(lat2_deg);
  SinCos dl = sincosd(ang_diff_deg(lon1_deg, lon2_deg));
  return atan2d(dl.s * p2.c, p1.c * p2.s - p1.s * p2.c * dl.c) + 0.0;
}

InverseSolution haversine_inverse(double lat1_deg, double lon1_deg, double lat2_deg,
                                  double lon2_deg, double radius_m) {
  SinCos p1 = sincosd(lat1_deg), p2 = sincosd(lat2_deg);
  SinCos dl = sincosd(ang_diff_deg(lon1_deg, lon2_deg));
  InverseSolution r;
  r.method = GeoMethod::kHaversine;
  r.s12_m = haversine_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg, radius_m);
  r.azi1_deg = atan2d(dl.s * p2.c, p1.c * p2.s - p1.s * p2.c * dl.c) + 0.0;
  // Forward azimuth at 2 = reverse of the bearing from 2 to 1.
  r.azi2_deg = atan2d(dl.s * p1.c, p1.c * p2.s * dl.c - p1.s * p2.c) + 0.0;
  return r;
}

DirectSolution haversine_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                                double radius_m) {
  SinCos p1 = sincosd(lat1_deg), a1 = sincosd(azi1_deg);
  double sigma = s12_m / radius_m;
  double ss = std::sin(sigma), cs = std::cos(sigma);
  double sin_alpha = p1.c * a1.s;  // Clairaut's constant
  double x = p1.s * ss - p1.c * cs * a1.c;
  DirectSolution r;
  r.method = GeoMethod::kHaversine;
  // atan2 rather than asin keeps the latitude well conditioned near the poles.
  r.lat2_deg = atan2d(p1.s * cs + p1.c * ss * a1.c, norm2(sin_alpha, x));
  r.lon2_deg = norm_deg(lon1_deg + atan2d(ss * a1.s, p1.c * cs - p1.s * ss * a1.c));
  r.azi2_deg = atan2d(sin_alpha, -x) + 0.0;
  return r;
}

// ---- Lower bound -------------------------------------------------------------------------------

double geodesic_lower_bound_m(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                              const Ellipsoid& e) {
  const double one_minus_f = 1 - e.f;
  SinCos p1 = sincos_lat(lat1_deg), p2 = sincos_lat(lat2_deg);
  double d1 = norm2(one_minus_f * p1.s, p1.c);
  double d2 = norm2(one_minus_f * p2.s, p2.c);
  // sin and cos of beta2 - beta1 from the identities
  //   sin(b2 - b1) = (1 - f) sin(lat2 - lat1) / (d1 d2),
  //   cos(b2 - b1) = (cos lat1 cos lat2 + (1 - f)^2 sin lat1 sin lat2) / (d1 d2),
  // which avoid the cancellation of subtracting nearly equal betas (short meridional steps,
  // where the bound has no slack to spare, stay accurate to a few ulp).
  double sdb = one_minus_f * std::sin((lat2_deg - lat1_deg) * kDegToRad) / (d1 * d2);
  double cdb = (p1.c * p2.c + one_minus_f * one_minus_f * p1.s * p2.s) / (d1 * d2);
  double hav_db = cdb >= 0 ? sdb * sdb / (2 * (1 + cdb)) : (1 - cdb) / 2;
  double sdl = std::sin(ang_diff_deg(lon1_deg, lon2_deg) * (kDegToRad / 2));
  double h = hav_db + (p1.c / d1) * (p2.c / d2) * sdl * sdl;
  // (1 - 1e-12) absorbs rounding (a few 1e-16 relative) so the bound holds in floating point.
  return 2 * e.b_m() * (1 - 1e-12) * std::asin(std::sqrt(std::min(h, 1.0)));
}

// ---- Vincenty ----------------------------------------------------------------------------------

InverseSolution vincenty_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                                 const Ellipsoid& e, int max_iterations) {
  InverseSolution r;
  r.method = GeoMethod::kVincenty;
  const double f = e.f, a = e.a_m, b = e.b_m();
  const double big_l = ang_diff_deg(lon1_deg, lon2_deg) * kDegToRad;
  SinCos u1 = reduced(sincos_lat(lat1_deg), 1 - f), u2 = reduced(sincos_lat(lat2_deg), 1 - f);

  double lambda = big_l;
  double sin_sigma = 0, cos_sigma = 1, sigma = 0, cos2_alpha = 1, cos_2sm = 0, sin_lambda = 0,
         cos_lambda = 1, t1 = 0, t2 = 0;
  bool done = false;
  int it = 0;
  while (it < max_iterations) {
    ++it;
    sin_lambda = std::sin(lambda);
    cos_lambda = std::cos(lambda);
    t1 = u2.c * sin_lambda;
    t2 = u1.c * u2.s - u1.s * u2.c * cos_lambda;
    sin_sigma = norm2(t1, t2);
    cos_sigma = u1.s * u2.s + u1.c * u2.c * cos_lambda;
    if (sin_sigma == 0) {
      // Coincident points (cos sigma > 0) are an answer; exactly antipodal ones (cos sigma < 0)
      // leave the azimuth undetermined, which is where Vincenty's method cannot decide.
      if (cos_sigma > 0) {
        r.iterations = it;
        return r;  // s12 = 0, azimuths 0
      }
      break;
    }
    sigma = std::atan2(sin_sigma, cos_sigma);
    double sin_alpha = u1.c * u2.c * sin_lambda / sin_sigma;
    cos2_alpha = 1 - sin_alpha * sin_alpha;
    // On the equator cos^2(alpha) = 0 and the term is 0 (Vincenty's remark after eq. 13).
    cos_2sm = cos2_alpha != 0 ? cos_sigma - 2 * u1.s * u2.s / cos2_alpha : 0;
    double next = big_l + vincenty_lambda_correction(f, sin_alpha, cos2_alpha, sigma, sin_sigma,
                                                     cos_sigma, cos_2sm);
    if (!std::isfinite(next) || std::abs(next) > std::numbers::pi) break;  // antipodal failure
    double step = std::abs(next - lambda);
    lambda = next;
    // Relative to the arc for short lines: there lambda itself is tiny and an absolute 1e-12
    // would stop before the azimuths settle.
    if (step < kVincentyTol_rad * std::min(1.0, sigma)) {
      done = true;
      break;
    }
  }
  r.iterations = it;
  if (!done) {
    r.converged = false;
    r.s12_m = r.azi1_deg = r.azi2_deg = std::numeric_limits<double>::quiet_NaN();
    return r;
  }
  // Final values at the converged lambda (re-evaluated rather than those of the previous step:
  // one more sin/cos/atan2, ~10 % of the call, buys ~5 um of distance on the worst lines).
  sin_lambda = std::sin(lambda);
  cos_lambda = std::cos(lambda);
  t1 = u2.c * sin_lambda;
  t2 = u1.c * u2.s - u1.s * u2.c * cos_lambda;
  sin_sigma = norm2(t1, t2);
  cos_sigma = u1.s * u2.s + u1.c * u2.c * cos_lambda;
  sigma = std::atan2(sin_sigma, cos_sigma);
  double sin_alpha = sin_sigma != 0 ? u1.c * u2.c * sin_lambda / sin_sigma : 0;
  cos2_alpha = 1 - sin_alpha * sin_alpha;
  cos_2sm = cos2_alpha != 0 ? cos_sigma - 2 * u1.s * u2.s / cos2_alpha : 0;

  double usq = cos2_alpha * (a * a - b * b) / (b * b);
  double big_a = vincenty_a(usq), big_b = vincenty_b(usq);
  r.s12_m = b * big_a * (sigma - vincenty_delta_sigma(big_b, sin_sigma, cos_sigma, cos_2sm));
  r.azi1_deg = atan2d(t1, t2) + 0.0;
  r.azi2_deg = atan2d(u1.c * sin_lambda, -u1.s * u2.c + u1.c * u2.s * cos_lambda) + 0.0;
  if (sigma > std::numbers::pi - kVincentyMinAntipodalGap_rad) {
    r.converged = false;
    r.ill_conditioned = true;
  }
  return r;
}

DirectSolution vincenty_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                               const Ellipsoid& e, int max_iterations) {
  DirectSolution r;
  r.method = GeoMethod::kVincenty;
  const double f = e.f, a = e.a_m, b = e.b_m();
  SinCos u1 = reduced(sincos_lat(lat1_deg), 1 - f), a1 = sincosd(azi1_deg);
  double sigma1 = std::atan2(u1.s, u1.c * a1.c);  // eq. 1
  double sin_alpha = u1.c * a1.s;                 // eq. 2
  double cos2_alpha = 1 - sin_alpha * sin_alpha;
  double usq = cos2_alpha * (a * a - b * b) / (b * b);
  double big_a = vincenty_a(usq), big_b = vincenty_b(usq);

  const double sigma0 = s12_m / (b * big_a);
  double sigma = sigma0, sin_sigma = 0, cos_sigma = 1, cos_2sm = 0;
  bool done = false;
  int it = 0;
  while (it < max_iterations) {
    ++it;
    sin_sigma = std::sin(sigma);
    cos_sigma = std::cos(sigma);
    cos_2sm = std::cos(2 * sigma1 + sigma);
    double next = sigma0 + vincenty_delta_sigma(big_b, sin_sigma, cos_sigma, cos_2sm);  // eq. 7
    double step = std::abs(next - sigma);
    sigma = next;
    if (step < kVincentyTol_rad) {
      done = true;
      break;
    }
    if (!std::isfinite(next)) break;
  }
  r.iterations = it;
  if (!done) {
    r.converged = false;
    r.lat2_deg = r.lon2_deg = r.azi2_deg = std::numeric_limits<double>::quiet_NaN();
    return r;
  }
  sin_sigma = std::sin(sigma);
  cos_sigma = std::cos(sigma);
  cos_2sm = std::cos(2 * sigma1 + sigma);
  double x = u1.s * sin_sigma - u1.c * cos_sigma * a1.c;
  r.lat2_deg =
      atan2d(u1.s * cos_sigma + u1.c * sin_sigma * a1.c, (1 - f) * norm2(sin_alpha, x));  // eq. 8
  double lambda = std::atan2(sin_sigma * a1.s, u1.c * cos_sigma - u1.s * sin_sigma * a1.c);
  double big_l = lambda - vincenty_lambda_correction(f, sin_alpha, cos2_alpha, sigma, sin_sigma,
                                                     cos_sigma, cos_2sm);
  r.lon2_deg = norm_deg(lon1_deg + big_l * kRadToDeg);
  r.azi2_deg = atan2d(sin_alpha, -x) + 0.0;  // eq. 12
  double sin_u2 = u1.s * cos_sigma + u1.c * sin_sigma * a1.c;
  double cos2_u2 = sin_alpha * sin_alpha + x * x;
  if (std::abs(sin_alpha * sin_u2) > kVincentyMaxAzi2Sensitivity * cos2_u2) {
    r.converged = false;
    r.ill_conditioned = true;
  }
  return r;
}

// ---- Karney ------------------------------------------------------------------------------------

InverseSolution karney_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                               const Ellipsoid& e) {
  InverseSolution r;
  r.method = GeoMethod::kKarney;
  with_geodesic(e, [&](const GeographicLib::Geodesic& g) {
    g.Inverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg, r.s12_m, r.azi1_deg, r.azi2_deg);
  });
  return r;
}

DirectSolution karney_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                             const Ellipsoid& e) {
  DirectSolution r;
  r.method = GeoMethod::kKarney;
  with_geodesic(e, [&](const GeographicLib::Geodesic& g) {
    g.Direct(lat1_deg, lon1_deg, azi1_deg, s12_m, r.lat2_deg, r.lon2_deg, r.azi2_deg);
  });
  return r;
}

// ---- Wrappers ----------------------------------------------------------------------------------

namespace {
// Vincenty's answer when accepted, otherwise Karney's (keeping Vincenty's iteration count).
template <class Solution, class KarneyFn>
Solution or_karney(const Solution& vincenty, KarneyFn&& karney) {
  if (vincenty.converged) return vincenty;
  Solution k = karney();
  k.iterations = vincenty.iterations;
  return k;
}
}  // namespace

InverseSolution geodesic_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                                 const Ellipsoid& e) {
  return or_karney(vincenty_inverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg, e),
                   [&] { return karney_inverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg, e); });
}

DirectSolution geodesic_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                               const Ellipsoid& e) {
  return or_karney(vincenty_direct(lat1_deg, lon1_deg, azi1_deg, s12_m, e),
                   [&] { return karney_direct(lat1_deg, lon1_deg, azi1_deg, s12_m, e); });
}

LatLon step_enu(double lat_deg, double lon_deg, double east_m, double north_m, const Ellipsoid& e) {
  double dist_m = std::hypot(east_m, north_m);
  if (dist_m == 0) return {lat_deg, norm_deg(lon_deg)};
  DirectSolution d = geodesic_direct(lat_deg, lon_deg, atan2d(east_m, north_m), dist_m, e);
  return {d.lat2_deg, d.lon2_deg};
}

}  // namespace skylane::planner::geo

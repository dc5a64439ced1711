#pragma once
// Geodesy on the sphere and on the WGS84 ellipsoid: Haversine (distance, bearings, destination),
// an admissible lower bound of the ellipsoidal geodesic distance for A*, Vincenty's (1975)
// inverse and direct formulae, and Karney's method (GeographicLib) as the always-converging
// reference and fallback.
//
// Conventions (the geodetic edge, so degrees as in GeographicLib):
//   lat in [-90, 90] degrees, lon any finite value in degrees (results in [-180, 180]),
//   azimuths clockwise from north in degrees, results in [-180, 180];
//   azi2 is the FORWARD azimuth at point 2 (direction of travel there), as in GeographicLib and
//   Vincenty's alpha2; the "back azimuth" at point 2 is azi2 +- 180.
//   Distances in metres. Inputs outside these ranges (NaN, |lat| > 90) give unspecified results:
//   validate at the edge (the `skylane geo` CLI does).
// None of these functions allocates or throws; all are thread-safe.
namespace skylane::planner::geo {

// Mean Earth radius R1 = (2a + b) / 3 of WGS84 (IUGG), metres.
inline constexpr double kMeanEarthRadius_m = 6371008.8;

struct Ellipsoid {
  double a_m;  // equatorial semi-axis
  double f;    // flattening (a - b) / a, 0 <= f < 1 (oblate)
  constexpr double b_m() const { return a_m * (1 - f); }
};

inline constexpr Ellipsoid kWgs84{6378137.0, 1 / 298.257223563};

enum class GeoMethod { kHaversine, kVincenty, kKarney };
const char* to_string(GeoMethod m);  // "haversine", "vincenty", "karney"

struct InverseSolution {
  double s12_m = 0;     // distance along the geodesic (great circle for Haversine)
  double azi1_deg = 0;  // forward azimuth at point 1
  double azi2_deg = 0;  // forward azimuth at point 2
  GeoMethod method = GeoMethod::kVincenty;  // who answered
  // false: Vincenty's answer is not accepted (the iteration did not converge, or it converged in
  // the nearly antipodal zone where the azimuths miss the documented accuracy); use the wrapper.
  bool converged = true;
  bool ill_conditioned = false;  // converged == false because of the accuracy gate, not divergence
  int iterations = 0;            // Vincenty's lambda iterations (0 for the others)
};

struct DirectSolution {
  double lat2_deg = 0;
  double lon2_deg = 0;  // in [-180, 180]
  double azi2_deg = 0;  // forward azimuth at the end point
  GeoMethod method = GeoMethod::kVincenty;
  bool converged = true;         // as in InverseSolution
  bool ill_conditioned = false;  // end azimuth too sensitive near a pole (see vincenty_direct)
  int iterations = 0;            // Vincenty's sigma iterations
};

// ---- Sphere ------------------------------------------------------------------------------------

// Great-circle distance by the Haversine formula on a sphere of radius radius_m (metres).
// Relative rounding error a few 1e-16 up to ~170 degrees of arc, coincident points exact (0);
// towards the antipode it grows to ~1e-8 (the formula's known weakness: asin near 1), ~0.2 m on
// the Earth. As a model of the Earth (R = 6371008.8 m) it is off from the WGS84 geodesic by up to
// ~0.5 %.
double haversine_m(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                   double radius_m = kMeanEarthRadius_m);

// Initial great-circle bearing from point 1 to point 2, degrees in [-180, 180]. Exact on the
// sphere (independent of the radius). Coincident points give 0; from a pole the bearing follows
// the GeographicLib convention (azimuth measured relative to the meridian lon1).
double initial_bearing_deg(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg);

// Spherical inverse: haversine_m, the initial bearing and the forward azimuth at point 2.
// method = kHaversine, converged = true.
InverseSolution haversine_inverse(double lat1_deg, double lon1_deg, double lat2_deg,
                                  double lon2_deg, double radius_m = kMeanEarthRadius_m);

// Spherical direct: the end point s12_m along the great circle leaving at azi1_deg.
// Exact on the sphere to rounding (~1e-15 relative), any s12_m (wraps round the sphere).
DirectSolution haversine_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                                double radius_m = kMeanEarthRadius_m);

// ---- Admissible lower bound (A* heuristic) -----------------------------------------------------

// A guaranteed lower bound of the geodesic distance on the ellipsoid `e`: the Haversine
// great-circle distance on the sphere of radius b (the polar semi-axis), evaluated on the
// REDUCED (parametric) latitudes beta, tan(beta) = (1 - f) tan(lat), longitudes unchanged.
//
// Why it is a bound: in (beta, lon) the ellipsoid's metric is
//   ds^2 = (a^2 sin^2 beta + b^2 cos^2 beta) dbeta^2 + a^2 cos^2 beta dlon^2,
// and the b-sphere's metric in the same coordinates is
//   ds^2 = b^2 dbeta^2 + b^2 cos^2 beta dlon^2.
// Both coefficients of the first are >= those of the second (a >= b), so every curve is at
// least as long on the ellipsoid as its image on the sphere; the image of the ellipsoidal
// geodesic is a curve on the sphere, hence no shorter than the great circle. The result is
// multiplied by (1 - 1e-12) so that rounding (a few 1e-16 relative) cannot break the bound.
// Tightness: the ratio to the true distance is in [b/a, 1] = [0.99665, 1] for WGS84 (worst for
// east-west lines on the equator, exact for meridians at the equator); on Karney's GeodTest-short
// it is >= 0.99665 (docs/geodesy.md has the figures). Cost: about 1.3 Haversines.
double geodesic_lower_bound_m(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                              const Ellipsoid& e = kWgs84);

// ---- Vincenty (1975) -----------------------------------------------------------------------

// Vincenty's inverse on ellipsoid `e`: iterates on the auxiliary-sphere longitude lambda until
// |delta lambda| < 1e-12 rad, at most max_iterations times. converged = false when
//  - the iteration does not settle in that many steps, lambda leaves [-pi, pi], or the points
//    are exactly antipodal (nearly antipodal points, where the method is known to fail): the
//    numbers are NaN;
//  - or it settles but the arc is within 0.6 degrees of antipodal (ill_conditioned = true; the
//    numbers are Vincenty's, with the distance still good but the azimuths off by up to
//    ~3e-3 deg m / m12 because of the truncated series).
// Call geodesic_inverse for an answer that is always valid.
// Accuracy where converged: distance within 0.08 mm and azimuths within 1e-7 degrees of
// Karney's exact solution on GeodTest-short (docs/geodesy.md has the maxima).
// Coincident points give s12 = 0 with azi1 = azi2 = 0.
InverseSolution vincenty_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                                 const Ellipsoid& e = kWgs84, int max_iterations = 200);

// Vincenty's direct on ellipsoid `e`: end point and forward azimuth after s12_m metres from
// (lat1, lon1) leaving at azi1. Iterates on sigma to 1e-12 rad (converges in a few steps for
// every |s12| up to half the meridian, and beyond). converged = false if max_iterations are
// exhausted (NaN results), or, with ill_conditioned = true and Vincenty's numbers kept, when the
// end point is so close to a pole that its azimuth, which turns by
// sin(alpha) sin(beta2) / cos^2(beta2) per radian of arc there, could miss 1e-7 degrees.
// Accuracy where converged: end point within 0.1 mm and azimuth within 1e-7 degrees of Karney's.
// Negative s12 goes backwards.
DirectSolution vincenty_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                               const Ellipsoid& e = kWgs84, int max_iterations = 200);

// ---- Karney (GeographicLib Geodesic) ----------------------------------------------------------

// Karney (2013), exact to ~15 nm for any pair of points, always converges. method = kKarney.
InverseSolution karney_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                               const Ellipsoid& e = kWgs84);
DirectSolution karney_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                             const Ellipsoid& e = kWgs84);

// ---- Robust wrappers -------------------------------------------------------------------------

// Vincenty where it converges, otherwise Karney; `method` says which answered. Never NaN for
// valid input, never more than max_iterations Vincenty steps plus one Karney solve.
InverseSolution geodesic_inverse(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg,
                                 const Ellipsoid& e = kWgs84);
DirectSolution geodesic_direct(double lat1_deg, double lon1_deg, double azi1_deg, double s12_m,
                               const Ellipsoid& e = kWgs84);

// Steps from (lat, lon) by a local horizontal displacement: east_m, north_m define the azimuth
// atan2(east, north) and the distance hypot(east, north) along the geodesic (geodesic_direct).
// Unlike a tangent-plane offset this stays exact for any step length. Zero step returns the
// start point (lon normalised to [-180, 180]).
struct LatLon {
  double lat_deg = 0;
  double lon_deg = 0;
};
LatLon step_enu(double lat_deg, double lon_deg, double east_m, double north_m,
                const Ellipsoid& e = kWgs84);

}  // namespace skylane::planner::geo

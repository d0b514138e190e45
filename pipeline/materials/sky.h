#pragma once
// Skies: the equirectangular convention, the sun estimated from an HDRI, the solar position
// and the Preetham (1999) analytic daylight model.
//
// World frame: right-handed, y up. Compass: north = −z, east = +x (so south = +z).
//
// Equirectangular convention (the same as shaders/equirect_to_cube.frag, which samples the
// map): texture coordinates (u, v) ∈ [0, 1]², v = 0 at the TOP row (row 0 of an Image).
//   azimuth   φ = (u − 0.5) · 2π   measured from −z (north) towards +x (east), φ ∈ [−π, π]
//   elevation θ = (0.5 − v) · π    above the horizon (+π/2 = zenith at the top row)
//   direction d = (sin φ · cos θ,  sin θ,  −cos φ · cos θ)
// Inverse: u = 0.5 + atan2(d.x, −d.z) / 2π, v = 0.5 − asin(d.y) / π. So the image centre looks
// north (−z), u = 0.75 looks east (+x), u = 0.25 west (−x), and the left/right edges south.
// Pixel (i, j) of a W × H map has its centre at u = (i + 0.5) / W, v = (j + 0.5) / H.
// The azimuth φ is therefore also the compass azimuth of solar_direction().
//
// Thread-safety: all functions are pure (make_preetham_sky parallelises internally).

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "pipeline/materials/image.h"

namespace sylva::materials {

// Unit direction of texture coordinates (u, v) (see above).
glm::dvec3 equirect_direction(double u, double v);
// Texture coordinates of a direction (need not be normalised; must be non-zero).
glm::dvec2 equirect_uv(const glm::dvec3& direction);
// Direction through the centre of pixel (i, j) of a width × height map.
glm::dvec3 equirect_pixel_direction(int i, int j, int width, int height);

struct SunEstimate {
  glm::dvec3 direction{0, 1, 0};  // unit vector towards the sun
  int pixel_x = 0, pixel_y = 0;   // centre of the brightest 3×3 neighbourhood
  double luminance = 0;           // summed luminance of that neighbourhood
  double elevation_deg = 0, azimuth_deg = 0;  // θ and φ of `direction`
};

// The sun of an equirectangular HDRI (≥ 3 channels, linear): the pixel whose 3×3 neighbourhood
// has the largest summed luminance (Rec. 709: 0.2126 R + 0.7152 G + 0.0722 B; wrapping
// horizontally, cut at the poles; ties go to the first in row-major order), refined to the
// centroid of the bright spot around it (texels within 4 pixel heights brighter than half
// way between the local minimum and maximum, weighted by luminance above that threshold
// times solid angle: sub-pixel accuracy, and the centre of a clipped flat-topped disc), and
// converted with the convention above. This fixes the reference's z = sin φ cos φ bug
// (forestgenerator.md §7.8): here z = −cos φ cos θ, consistent with equirect_uv().
SunEstimate estimate_sun(const Image& hdri);

// ---- solar position ----------------------------------------------------------------------
//
// Declination after Spencer (1971, "Fourier series representation of the position of the
// sun") with the fractional-year angle Γ = 2π (day − 1) / 365; hour angle
// h = 15° · (solar_time − 12) (apparent local solar time, so no equation of time or longitude
// is needed); then sin α = sin φ sin δ + cos φ cos δ cos h and the azimuth from north towards
// east A = atan2(−sin h · cos δ, cos φ sin δ − sin φ cos δ cos h). Accuracy ≈ 0.1° for
// declination; no refraction.
struct SolarPosition {
  double elevation_deg = 0;  // above the horizon (negative at night)
  double azimuth_deg = 0;    // from north (−z) towards east (+x), in (−180, 180]
  glm::dvec3 direction{0, 1, 0};  // unit, towards the sun (world frame above)
};
SolarPosition solar_position(double solar_time_hours, double latitude_deg, int day_of_year);

// ---- Preetham, Shirley & Smits 1999, "A Practical Analytic Model for Daylight" ----------

struct PreethamOptions {
  glm::dvec3 sun_direction{0, 1, 0};  // towards the sun (normalised here); may be below the horizon
  double turbidity = 3.0;             // T ∈ [1.7, 10]: 2 clear, 3 typical, 6+ hazy
  int width = 1024, height = 512;     // equirectangular map size (2:1)
  double luminance_scale = 0.1;       // map value per kcd/m² (zenith ≈ 1 for a high sun at T 3)
  double sun_intensity = 4.0;         // sun colour = intensity × atmospheric transmittance
  double sun_radius_deg = 0.5;        // angular radius of the painted sun disc
  glm::dvec3 ground_albedo{0.1, 0.1, 0.1};  // lower hemisphere: albedo × mean horizon radiance
};

struct PreethamSky {
  Image environment;            // RGB float, linear Rec. 709, equirectangular (convention above)
  glm::dvec3 sun_colour{0};     // linear RGB, for the renderer's sun light (render.sun_colour)
  glm::dvec3 sun_direction{0, 1, 0};
};

// The Perez-model sky radiance of Preetham et al. for the given sun and turbidity (Y from the
// zenith luminance formula, chromaticity x, y from the zenith chromaticity matrices and the
// Perez coefficients of the paper's Appendix A.2), converted xyY → XYZ → linear Rec. 709 and
// scaled by luminance_scale. Directions below the horizon get the ground colour. The sun
// disc (radius sun_radius_deg, at least 0.75 pixel) is painted with radiance such that its
// solid angle integrates to sun_colour (supersampled 4×4 in the pixels it touches). The sun colour is the Rayleigh and aerosol
// (Ångström, α = 1.3, β = 0.04608 T − 0.04586) transmittance of Preetham's Appendix A at 680,
// 550 and 440 nm along the relative optical mass of Kasten (1966), times sun_intensity.
PreethamSky make_preetham_sky(const PreethamOptions& options);

// Rec. 709 luminance of linear RGB.
inline double luminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }

}  // namespace sylva::materials

// RefractiveCamera::ProjectPoints and AirRayDirections: the exact and straight
// models for many points at once.
//
// The points are processed in chunks of kLanes, as structure-of-arrays data,
// by loops without data-dependent branches (a lane's outcome is a status
// value and selects), which the compiler vectorises: SSE2 on every x86-64,
// and AVX2 where the CPU has it (chosen once at run time; the environment
// variable FISHMOCAP_SIMD=baseline keeps the baseline build). A lane
// evaluates the same formulas as the per-point functions of
// refractive_camera.cc, in the same order; the tests compare the two.
// This file is compiled with -fno-math-errno and -fno-trapping-math
// (camera/CMakeLists.txt), without which square roots and selects do not
// vectorise; every argument of a square root here is >= 0, and no code in
// fishmocap enables floating-point traps.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr int kLanes = 32;

// The camera as plain numbers: the kernels see no Eigen types, so that they
// can be compiled for another instruction set than the rest of the program.
struct BatchModel {
  double center[3];
  double normal[3];     // unit, from the water towards the camera
  double rotation[9];   // cam_from_world, row-major
  double water_min[3];  // the water volume, world, metres
  double water_max[3];
  double camera_height;  // above the inner face, metres
  double air_height;     // above the outer face, metres
  double glass_thickness;
  double n_air, n_glass, n_water;
  int num_apertures;
  struct Aperture {
    double height;
    double axis_u[3], axis_v[3];
    double u_min, u_max, v_min, v_max;
  } apertures[FlatInterface::kMaxApertures];
  double fx, fy, cx, cy;
  double distortion[8];  // OpenCV's order
  double max_radius_squared;
  double width, height;  // pixels
};

// Status values of the lanes: Visibility's, as 64-bit integers so that a
// status vector has as many lanes as a double vector.
using Status = std::int64_t;
constexpr Status kOk = Status(Visibility::kOk);

// Gathers the n <= kLanes points xyz[3i..3i+2] into lanes; lanes from n on
// repeat point 0, so that they converge with the others.
[[gnu::always_inline]] inline void Gather(const double* xyz, int n, double (&p)[3][kLanes]) {
  for (int i = 0; i < kLanes; ++i) {
    const int source = i < n ? i : 0;
    for (int k = 0; k < 3; ++k) p[k][i] = xyz[3 * source + k];
  }
}

// The exact model's solve for a chunk: each point in its plane of refraction
// (RefractiveCamera::InPlaneOfRefraction) and u = tan(angle in air) of its
// path (RefractiveCamera::SolveAirTangent); metres.
struct SolveLanes {
  alignas(64) double lateral_vector[3][kLanes];
  alignas(64) double lateral[kLanes];
  alignas(64) double depth[kLanes];  // clamped at 0
  alignas(64) double u[kLanes];
  alignas(64) Status status[kLanes];  // kNotInWater above the inner face
};

[[gnu::always_inline]] inline void SolveChunk(const BatchModel& m, const double (&p)[3][kLanes], SolveLanes* out) {
  SolveLanes& lanes = *out;
  for (int i = 0; i < kLanes; ++i) {
    const double from_center[3] = {p[0][i] - m.center[0], p[1][i] - m.center[1], p[2][i] - m.center[2]};
    const double along_normal = from_center[0] * m.normal[0] + from_center[1] * m.normal[1] +
                                from_center[2] * m.normal[2];
    for (int k = 0; k < 3; ++k) lanes.lateral_vector[k][i] = from_center[k] - along_normal * m.normal[k];
    lanes.lateral[i] = std::sqrt(lanes.lateral_vector[0][i] * lanes.lateral_vector[0][i] +
                                 lanes.lateral_vector[1][i] * lanes.lateral_vector[1][i] +
                                 lanes.lateral_vector[2][i] * lanes.lateral_vector[2][i]);
    const double signed_depth = -(along_normal + m.camera_height);
    lanes.status[i] = signed_depth < 0.0 ? Status(Visibility::kNotInWater) : kOk;
    lanes.depth[i] = signed_depth < 0.0 ? 0.0 : signed_depth;
  }
  // Halley's method on f(u) = r, lane by lane as SolveAirTangent, until every
  // lane has converged.
  const double t = m.glass_thickness;
  const double n_air2 = m.n_air * m.n_air;
  const double glass_n2 = m.n_glass * m.n_glass, glass_k = glass_n2 - n_air2;
  const double water_n2 = m.n_water * m.n_water, water_k = water_n2 - n_air2;
  const double* lateral = lanes.lateral;
  const double* depth = lanes.depth;
  double* u = lanes.u;
  alignas(64) double low[kLanes], high[kLanes];
  alignas(64) Status done[kLanes];
  for (int i = 0; i < kLanes; ++i) {
    low[i] = lateral[i] / (m.air_height + t * m.n_air / m.n_glass + depth[i] * m.n_air / m.n_water);
    high[i] = lateral[i] / m.air_height;
    u[i] = low[i];
    done[i] = lateral[i] < 1e-12 ? 1 : 0;
  }
  for (int iteration = 0; iteration < 100; ++iteration) {
    Status remaining = 0;
    for (int i = 0; i < kLanes; ++i) {
      const double u2 = u[i] * u[i];
      const double inv_q_glass = 1.0 / std::sqrt(glass_n2 + glass_k * u2);
      const double inv_q_water = 1.0 / std::sqrt(water_n2 + water_k * u2);
      const double glass_term = t * glass_n2 * inv_q_glass * inv_q_glass * inv_q_glass;
      const double water_term = depth[i] * water_n2 * inv_q_water * inv_q_water * inv_q_water;
      const double value =
          m.air_height * u[i] + m.n_air * u[i] * (t * inv_q_glass + depth[i] * inv_q_water) - lateral[i];
      const double slope = m.air_height + m.n_air * (glass_term + water_term);
      const double curvature = -3.0 * m.n_air * u[i] *
                               (glass_term * glass_k * inv_q_glass * inv_q_glass +
                                water_term * water_k * inv_q_water * inv_q_water);
      low[i] = value < 0.0 ? u[i] : low[i];
      high[i] = value < 0.0 ? high[i] : u[i];
      const double step = -value * slope / (slope * slope - 0.5 * value * curvature);
      const Status converged = std::abs(step) <= 1e-5 * u[i] ? 1 : 0;
      const double next = u[i] + step;
      const Status bracketed = (next > low[i]) & (next < high[i]) ? 1 : 0;
      const double safe = bracketed ? next : 0.5 * (low[i] + high[i]);
      u[i] = done[i] ? u[i] : (converged ? next : safe);
      done[i] = done[i] | converged;
      remaining += 1 - done[i];
    }
    if (remaining == 0) break;
  }
}

// RefractiveCamera::AirRayDirection for a chunk: the unnormalised world
// directions, direction[k][i], and status[i] kNotInWater where there is none
// (exact model: the point is above the inner face), kOk elsewhere.
template <bool kExact>
[[gnu::always_inline]] inline void AirDirectionsChunk(const BatchModel& m, const double (&p)[3][kLanes],
                                                      double (&direction)[3][kLanes], Status (&status)[kLanes]) {
  if (!kExact) {
    for (int i = 0; i < kLanes; ++i) status[i] = kOk;
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < kLanes; ++i) direction[k][i] = p[k][i] - m.center[k];
    }
    return;
  }
  SolveLanes lanes;
  SolveChunk(m, p, &lanes);
  for (int i = 0; i < kLanes; ++i) {
    status[i] = lanes.status[i];
    const double scale = lanes.lateral[i] < 1e-12 ? 0.0 : lanes.u[i] / lanes.lateral[i];
    for (int k = 0; k < 3; ++k) direction[k][i] = scale * lanes.lateral_vector[k][i] - m.normal[k];
  }
}

// RefractiveCamera::ProjectionJacobian for a chunk, analytically: d pixel / d
// point (pixels per metre) of the first n lanes into jacobian[6i..6i+5],
// column-major 2×3. With the air direction a = s l - n (s = u / r, l the
// lateral vector, P = I - n nᵀ its derivative), the implicit-function theorem
// on f(u; r, d) = r gives du/dp = (l̂ / f'(u) + n_air u / (q_water f'(u)) n)ᵀ;
// then the pinhole's chain: rotation, division by z, distortion, focal lengths.
template <bool kExact>
[[gnu::always_inline]] inline void JacobiansChunk(const BatchModel& m, const double* xyz, int n, double* jacobian) {
  alignas(64) double p[3][kLanes];
  Gather(xyz, n, p);
  SolveLanes lanes;
  if (kExact) SolveChunk(m, p, &lanes);
  const double t = m.glass_thickness;
  const double glass_n2 = m.n_glass * m.n_glass, water_n2 = m.n_water * m.n_water, n_air2 = m.n_air * m.n_air;
  const double* d = m.distortion;
  alignas(64) double out[6][kLanes];
  for (int i = 0; i < kLanes; ++i) {
    double air[3], dair[3][3];  // the air direction and d air / d point
    if (kExact) {
      const double u = lanes.u[i], r = lanes.lateral[i], depth = lanes.depth[i];
      const double inv_q_glass = 1.0 / std::sqrt(glass_n2 + (glass_n2 - n_air2) * u * u);
      const double inv_q_water = 1.0 / std::sqrt(water_n2 + (water_n2 - n_air2) * u * u);
      const double slope = m.air_height + m.n_air * (t * glass_n2 * inv_q_glass * inv_q_glass * inv_q_glass +
                                                     depth * water_n2 * inv_q_water * inv_q_water * inv_q_water);
      // On the normal through the camera u / r -> 1 / f'(0), which depends on
      // the depth only.
      const bool on_axis = r < 1e-12;
      const double axis_slope = m.air_height + t * m.n_air / m.n_glass + depth * m.n_air / m.n_water;
      const double inverse_r = on_axis ? 0.0 : 1.0 / r;
      const double scale = on_axis ? 1.0 / axis_slope : u * inverse_r;
      const double du_along_normal = m.n_air * u * inv_q_water / slope;
      const double axis_ds = m.n_air / m.n_water / (axis_slope * axis_slope);
      double ds[3];  // d scale / d point
      for (int k = 0; k < 3; ++k) {
        const double unit_lateral = lanes.lateral_vector[k][i] * inverse_r;
        const double du = unit_lateral / slope + du_along_normal * m.normal[k];
        ds[k] = on_axis ? axis_ds * m.normal[k] : du * inverse_r - scale * inverse_r * unit_lateral;
      }
      for (int row = 0; row < 3; ++row) {
        air[row] = scale * lanes.lateral_vector[row][i] - m.normal[row];
        for (int k = 0; k < 3; ++k) {
          const double projector = (row == k ? 1.0 : 0.0) - m.normal[row] * m.normal[k];
          dair[row][k] = lanes.lateral_vector[row][i] * ds[k] + scale * projector;
        }
      }
    } else {
      for (int row = 0; row < 3; ++row) {
        air[row] = p[row][i] - m.center[row];
        for (int k = 0; k < 3; ++k) dair[row][k] = row == k ? 1.0 : 0.0;
      }
    }
    double in_cam[3], dcam[3][3];
    for (int row = 0; row < 3; ++row) {
      in_cam[row] = m.rotation[3 * row] * air[0] + m.rotation[3 * row + 1] * air[1] + m.rotation[3 * row + 2] * air[2];
      for (int k = 0; k < 3; ++k) {
        dcam[row][k] = m.rotation[3 * row] * dair[0][k] + m.rotation[3 * row + 1] * dair[1][k] +
                      m.rotation[3 * row + 2] * dair[2][k];
      }
    }
    const double inverse_z = 1.0 / in_cam[2];
    const double x = in_cam[0] * inverse_z, y = in_cam[1] * inverse_z;
    // Distortion (PinholeCamera::Distort) and its 2×2 derivative.
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double numerator = 1.0 + d[0] * r2 + d[1] * r4 + d[4] * r6;
    const double denominator = 1.0 + d[5] * r2 + d[6] * r4 + d[7] * r6;
    const double radial = numerator / denominator;
    const double dradial_dr2 = ((d[0] + 2.0 * d[1] * r2 + 3.0 * d[4] * r4) * denominator -
                                numerator * (d[5] + 2.0 * d[6] * r2 + 3.0 * d[7] * r4)) /
                               (denominator * denominator);
    const double dxd_dx = radial + x * dradial_dr2 * 2.0 * x + 2.0 * d[2] * y + 6.0 * d[3] * x;
    const double dxd_dy = x * dradial_dr2 * 2.0 * y + 2.0 * d[2] * x + 2.0 * d[3] * y;
    const double dyd_dx = y * dradial_dr2 * 2.0 * x + 2.0 * d[2] * x + 2.0 * d[3] * y;
    const double dyd_dy = radial + y * dradial_dr2 * 2.0 * y + 6.0 * d[2] * y + 2.0 * d[3] * x;
    for (int k = 0; k < 3; ++k) {
      const double dx = (dcam[0][k] - x * dcam[2][k]) * inverse_z;
      const double dy = (dcam[1][k] - y * dcam[2][k]) * inverse_z;
      out[2 * k][i] = m.fx * (dxd_dx * dx + dxd_dy * dy);
      out[2 * k + 1][i] = m.fy * (dyd_dx * dx + dyd_dy * dy);
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int e = 0; e < 6; ++e) jacobian[6 * i + e] = out[e][i];
  }
}

// PinholeCamera::IsInDistortionDomain, Distort, ProjectNormalized and, with
// kCheckImage, IsInImage for a chunk of camera-frame directions: a lane whose
// status is kOk keeps it when its checks pass (else kOutsideImage) and gets
// its pixel; the other lanes get NaN.
template <bool kCheckImage>
[[gnu::always_inline]] inline void PinholeLanes(const BatchModel& m, const double (&in_cam)[3][kLanes],
                                                double (&pixel)[2][kLanes], Status (&status)[kLanes]) {
  const double* d = m.distortion;
  for (int i = 0; i < kLanes; ++i) {
    const double inverse_z = 1.0 / in_cam[2][i];
    const double x = in_cam[0][i] * inverse_z, y = in_cam[1][i] * inverse_z;
    const double r2 = x * x + y * y;
    const double r4 = r2 * r2, r6 = r4 * r2;
    const double radial = (1.0 + d[0] * r2 + d[1] * r4 + d[4] * r6) / (1.0 + d[5] * r2 + d[6] * r4 + d[7] * r6);
    const double xy2 = 2.0 * x * y;
    const double distorted_x = x * radial + d[2] * xy2 + d[3] * (r2 + 2.0 * x * x);
    const double distorted_y = y * radial + d[2] * (r2 + 2.0 * y * y) + d[3] * xy2;
    const double column = m.fx * distorted_x + m.cx, row = m.fy * distorted_y + m.cy;
    const Status in_domain = r2 <= m.max_radius_squared ? 1 : 0;
    const Status on_image =
        (column >= -0.5) & (column <= m.width - 0.5) & (row >= -0.5) & (row <= m.height - 0.5) ? 1 : 0;
    Status s = status[i];
    s = (s == kOk) & (in_domain == 0) ? Status(Visibility::kOutsideImage) : s;
    if (kCheckImage) s = (s == kOk) & (on_image == 0) ? Status(Visibility::kOutsideImage) : s;
    status[i] = s;
    pixel[0][i] = s == kOk ? column : std::numeric_limits<double>::quiet_NaN();
    pixel[1][i] = s == kOk ? row : std::numeric_limits<double>::quiet_NaN();
  }
}

// RefractiveCamera::AirRayPixels for a chunk.
template <bool kExact>
[[gnu::always_inline]] inline void AirPixelsChunk(const BatchModel& m, const double* xyz, int n, double* directions,
                                                  double* xy, char* in_view) {
  alignas(64) double p[3][kLanes], direction[3][kLanes], in_cam[3][kLanes], pixel[2][kLanes];
  alignas(64) Status status[kLanes];
  Gather(xyz, n, p);
  AirDirectionsChunk<kExact>(m, p, direction, status);
  for (int i = 0; i < kLanes; ++i) {
    for (int row = 0; row < 3; ++row) {
      in_cam[row][i] = m.rotation[3 * row] * direction[0][i] + m.rotation[3 * row + 1] * direction[1][i] +
                       m.rotation[3 * row + 2] * direction[2][i];
    }
    status[i] = (status[i] == kOk) & (in_cam[2][i] <= 0.0) ? Status(Visibility::kBehindCamera) : status[i];
  }
  PinholeLanes</*kCheckImage=*/false>(m, in_cam, pixel, status);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) directions[3 * i + k] = direction[k][i];
    xy[2 * i] = pixel[0][i];
    xy[2 * i + 1] = pixel[1][i];
    in_view[i] = status[i] == kOk ? 1 : 0;
  }
}

// RefractiveCamera::CheckPath for a chunk: statuses and pixels, xy[2i..2i+1]
// (NaN where the status is not kOk), of the first n lanes.
template <bool kExact>
[[gnu::always_inline]] inline void ProjectChunk(const BatchModel& m, const double* xyz, int n, double* xy,
                                                Visibility* visibility) {
  alignas(64) double p[3][kLanes], direction[3][kLanes];
  alignas(64) Status status[kLanes];
  Gather(xyz, n, p);
  AirDirectionsChunk<kExact>(m, p, direction, status);
  for (int i = 0; i < kLanes; ++i) {
    Status in_water = 1;
    for (int k = 0; k < 3; ++k) in_water &= (p[k][i] >= m.water_min[k]) & (p[k][i] <= m.water_max[k]) ? 1 : 0;
    status[i] = in_water ? status[i] : Status(Visibility::kNotInWater);
  }
  // The air direction in the camera frame, and the path's crossings of the
  // outer face and, in the glass, its direction scaled to unit descent.
  alignas(64) double in_cam[3][kLanes], inverse_descent[kLanes], outer[3][kLanes], glass[3][kLanes];
  for (int i = 0; i < kLanes; ++i) {
    const double air[3] = {direction[0][i], direction[1][i], direction[2][i]};
    for (int r = 0; r < 3; ++r) {
      in_cam[r][i] = m.rotation[3 * r] * air[0] + m.rotation[3 * r + 1] * air[1] + m.rotation[3 * r + 2] * air[2];
    }
    const double descent = -(m.normal[0] * air[0] + m.normal[1] * air[1] + m.normal[2] * air[2]);
    Status s = status[i];
    s = (s == kOk) & (in_cam[2][i] <= 0.0) ? Status(Visibility::kBehindCamera) : s;
    s = (s == kOk) & (descent <= 0.0) ? Status(Visibility::kOutsideAperture) : s;
    status[i] = s;
    inverse_descent[i] = 1.0 / descent;
    double lateral_squared = 0.0;
    for (int k = 0; k < 3; ++k) {
      outer[k][i] = m.center[k] + (m.air_height * inverse_descent[i]) * air[k];
      glass[k][i] = inverse_descent[i] * air[k];
      const double lateral = glass[k][i] + m.normal[k];
      lateral_squared += lateral * lateral;
    }
    if (kExact) {
      const double n_glass2 = m.n_glass * m.n_glass, n_air2 = m.n_air * m.n_air;
      const double q_glass = std::sqrt(n_glass2 + (n_glass2 - n_air2) * lateral_squared);
      for (int k = 0; k < 3; ++k) glass[k][i] = (m.n_air / q_glass) * (glass[k][i] + m.normal[k]) - m.normal[k];
    }
  }
  for (int a = 0; a < m.num_apertures; ++a) {
    const BatchModel::Aperture& aperture = m.apertures[a];
    if (aperture.height > m.camera_height) continue;  // the camera is below this opening
    const bool in_air = aperture.height >= m.glass_thickness;
    const double air_scale = m.camera_height - aperture.height, glass_scale = m.glass_thickness - aperture.height;
    for (int i = 0; i < kLanes; ++i) {
      double cu = 0.0, cv = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double crossing = in_air ? m.center[k] + (air_scale * inverse_descent[i]) * direction[k][i]
                                       : outer[k][i] + glass_scale * glass[k][i];
        cu += aperture.axis_u[k] * crossing;
        cv += aperture.axis_v[k] * crossing;
      }
      const Status inside =
          (cu >= aperture.u_min) & (cu <= aperture.u_max) & (cv >= aperture.v_min) & (cv <= aperture.v_max) ? 1 : 0;
      status[i] = (status[i] == kOk) & (inside == 0) ? Status(Visibility::kOutsideAperture) : status[i];
    }
  }
  alignas(64) double pixel[2][kLanes];
  PinholeLanes</*kCheckImage=*/true>(m, in_cam, pixel, status);
  for (int i = 0; i < n; ++i) {
    xy[2 * i] = pixel[0][i];
    xy[2 * i + 1] = pixel[1][i];
    visibility[i] = Visibility(status[i]);
  }
}

template <bool kExact>
[[gnu::always_inline]] inline void ProjectAll(const BatchModel& m, const double* xyz, int count, double* xy,
                                              Visibility* visibility) {
  for (int begin = 0; begin < count; begin += kLanes) {
    const int n = count - begin < kLanes ? count - begin : kLanes;
    ProjectChunk<kExact>(m, xyz + 3 * begin, n, xy + 2 * begin, visibility + begin);
  }
}

template <bool kExact>
[[gnu::always_inline]] inline void AirPixelsAll(const BatchModel& m, const double* xyz, int count, double* directions,
                                                double* xy, char* in_view) {
  for (int begin = 0; begin < count; begin += kLanes) {
    const int n = count - begin < kLanes ? count - begin : kLanes;
    AirPixelsChunk<kExact>(m, xyz + 3 * begin, n, directions + 3 * begin, xy + 2 * begin, in_view + begin);
  }
}

template <bool kExact>
[[gnu::always_inline]] inline void JacobiansAll(const BatchModel& m, const double* xyz, int count, double* jacobian) {
  for (int begin = 0; begin < count; begin += kLanes) {
    const int n = count - begin < kLanes ? count - begin : kLanes;
    JacobiansChunk<kExact>(m, xyz + 3 * begin, n, jacobian + 6 * begin);
  }
}

template <bool kExact>
[[gnu::always_inline]] inline void AirDirectionsAll(const BatchModel& m, const double* xyz, int count,
                                                    double* directions, char* ok) {
  alignas(64) double p[3][kLanes], direction[3][kLanes];
  alignas(64) Status status[kLanes];
  for (int begin = 0; begin < count; begin += kLanes) {
    const int n = count - begin < kLanes ? count - begin : kLanes;
    Gather(xyz + 3 * begin, n, p);
    AirDirectionsChunk<kExact>(m, p, direction, status);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) directions[3 * (begin + i) + k] = direction[k][i];
      ok[begin + i] = status[i] == kOk ? 1 : 0;
    }
  }
}

BatchModel MakeBatchModel(const RefractiveCamera& camera) {
  const FlatInterface& face = camera.interface();
  const PinholeCamera& pinhole = camera.pinhole();
  BatchModel m;
  const Eigen::Matrix3d rotation = camera.cam_from_world().rotation.toRotationMatrix();
  for (int k = 0; k < 3; ++k) {
    m.center[k] = camera.center_in_world()(k);
    m.normal[k] = face.normal(k);
    m.water_min[k] = face.water_volume.min()(k);
    m.water_max[k] = face.water_volume.max()(k);
    for (int c = 0; c < 3; ++c) m.rotation[3 * k + c] = rotation(k, c);
  }
  m.camera_height = face.normal.dot(camera.center_in_world()) - face.inner_offset;
  m.air_height = m.camera_height - face.glass_thickness;
  m.glass_thickness = face.glass_thickness;
  m.n_air = face.n_air;
  m.n_glass = face.n_glass;
  m.n_water = face.n_water;
  m.num_apertures = face.num_apertures;
  for (int a = 0; a < face.num_apertures; ++a) {
    const ApertureRectangle& from = face.apertures[a];
    BatchModel::Aperture& to = m.apertures[a];
    to.height = from.height;
    for (int k = 0; k < 3; ++k) {
      to.axis_u[k] = from.axis_u(k);
      to.axis_v[k] = from.axis_v(k);
    }
    to.u_min = from.u_min;
    to.u_max = from.u_max;
    to.v_min = from.v_min;
    to.v_max = from.v_max;
  }
  m.fx = pinhole.fx();
  m.fy = pinhole.fy();
  m.cx = pinhole.cx();
  m.cy = pinhole.cy();
  for (int k = 0; k < 8; ++k) m.distortion[k] = pinhole.distortion()[k];
  m.max_radius_squared = pinhole.max_distortion_radius_squared();
  m.width = pinhole.width();
  m.height = pinhole.height();
  return m;
}

// One batch call: which kernel, its points xyz[3i..3i+2], and its outputs.
enum class Kernel { kProject, kAirDirections, kAirPixels, kJacobians };
struct Batch {
  Kernel kernel;
  const double* xyz;
  int count;
  double* out;             // pixels (2 per point), directions (3) or Jacobians (6)
  double* pixels;          // kAirPixels (with the directions in out)
  Visibility* visibility;  // kProject
  char* ok;                // kAirDirections, kAirPixels
};

template <bool kExact>
[[gnu::always_inline]] inline void RunKernel(const BatchModel& m, const Batch& batch) {
  switch (batch.kernel) {
    case Kernel::kProject: ProjectAll<kExact>(m, batch.xyz, batch.count, batch.out, batch.visibility); break;
    case Kernel::kAirDirections: AirDirectionsAll<kExact>(m, batch.xyz, batch.count, batch.out, batch.ok); break;
    case Kernel::kAirPixels:
      AirPixelsAll<kExact>(m, batch.xyz, batch.count, batch.out, batch.pixels, batch.ok);
      break;
    case Kernel::kJacobians: JacobiansAll<kExact>(m, batch.xyz, batch.count, batch.out); break;
  }
}

// The kernels, compiled for the baseline instruction set and, on x86-64, for
// AVX2 (without FMA, so that both give the same rounding).
template <bool kExact>
void RunBaseline(const BatchModel& m, const Batch& batch) {
  RunKernel<kExact>(m, batch);
}
#if defined(__x86_64__) && defined(__GNUC__)
template <bool kExact>
[[gnu::target("avx2")]] void RunAvx2(const BatchModel& m, const Batch& batch) {
  RunKernel<kExact>(m, batch);
}
#endif

// True when the AVX2 kernels run: the CPU has AVX2 and FISHMOCAP_SIMD is not
// "baseline". Decided once per process.
bool UseAvx2() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool use_avx2 = [] {
    const char* requested = std::getenv("FISHMOCAP_SIMD");
    return __builtin_cpu_supports("avx2") && !(requested != nullptr && std::string(requested) == "baseline");
  }();
  return use_avx2;
#else
  return false;
#endif
}

// Runs the batch with the exact (true) or straight model.
void Run(const RefractiveCamera& camera, bool exact, const Batch& batch) {
  const BatchModel model = MakeBatchModel(camera);
#if defined(__x86_64__) && defined(__GNUC__)
  if (UseAvx2()) {
    (exact ? RunAvx2<true> : RunAvx2<false>)(model, batch);
    return;
  }
#endif
  (exact ? RunBaseline<true> : RunBaseline<false>)(model, batch);
}

}  // namespace

const char* RefractiveCamera::BatchInstructionSet() { return UseAvx2() ? "avx2" : "baseline"; }

void RefractiveCamera::ProjectPoints(const Eigen::Vector3d* points, int count, RefractionMethod method,
                                     Eigen::Vector2d* pixels, Visibility* visibility) const {
  if (count <= 0) return;
  if (method == RefractionMethod::kPaper) {
    for (int i = 0; i < count; ++i) {
      pixels[i].setConstant(std::numeric_limits<double>::quiet_NaN());
      visibility[i] = Project(points[i], method, &pixels[i]);
    }
    return;
  }
  Run(*this, method == RefractionMethod::kExact,
      {Kernel::kProject, points->data(), count, pixels->data(), nullptr, visibility, nullptr});
}

void RefractiveCamera::AirRayDirections(const Eigen::Vector3d* points, int count, RefractionMethod method,
                                        Eigen::Vector3d* directions, char* ok) const {
  if (count <= 0) return;
  if (method == RefractionMethod::kPaper) {
    for (int i = 0; i < count; ++i) ok[i] = AirRayDirection(points[i], method, &directions[i]) ? 1 : 0;
    return;
  }
  Run(*this, method == RefractionMethod::kExact,
      {Kernel::kAirDirections, points->data(), count, directions->data(), nullptr, nullptr, ok});
}

void RefractiveCamera::AirRayPixels(const Eigen::Vector3d* points, int count, RefractionMethod method,
                                    Eigen::Vector3d* directions, Eigen::Vector2d* pixels, char* in_view) const {
  if (count <= 0) return;
  if (method == RefractionMethod::kPaper) {
    for (int i = 0; i < count; ++i) {
      pixels[i].setConstant(std::numeric_limits<double>::quiet_NaN());
      in_view[i] = 0;
      if (!AirRayDirection(points[i], method, &directions[i])) continue;
      const Eigen::Vector3d in_cam = rotation_cam_from_world_ * directions[i];
      if (in_cam.z() <= 0.0 || !pinhole_.IsInDistortionDomain(in_cam.hnormalized())) continue;
      pixels[i] = pinhole_.ProjectDirection(in_cam);
      in_view[i] = 1;
    }
    return;
  }
  Run(*this, method == RefractionMethod::kExact,
      {Kernel::kAirPixels, points->data(), count, directions->data(), pixels->data(), nullptr, in_view});
}

void RefractiveCamera::ProjectionJacobians(const Eigen::Vector3d* points, int count, RefractionMethod method,
                                           Eigen::Matrix<double, 2, 3>* jacobians) const {
  FISHMOCAP_CHECK(method != RefractionMethod::kPaper) << "the paper refraction method has no derivative";
  if (count <= 0) return;
  Run(*this, method == RefractionMethod::kExact,
      {Kernel::kJacobians, points->data(), count, jacobians->data(), nullptr, nullptr, nullptr});
}

}  // namespace fishmocap

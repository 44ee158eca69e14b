// Surface effects: a mirror of sim/dynamics/surface.py (SurfaceModel.__call__ and the laws it calls),
// with the same names and the same early-outs, in the paper's frames (NED earth, FRD body).
//
// - propeller emergence: each thruster's loads times the submerged fraction of its disc,
//   optionally times a C1 ventilation factor;
// - buoyancy loss: B V_sub / V_hull, the centre of buoyancy moved with the centroid of the
//   submerged volume, by the Gauss-Legendre nodes that Python wrote into the model;
// - free-surface damping: -tau rho g b v_z on each strip of the hull piercing the surface.
//
// The early-outs (a deep propeller, a fully submerged hull, no strip piercing the surface)
// are Python's, and return exactly what the full computation would: factor 1, the paper's
// buoyancy, no wrench.

#include <math.h>

#include "law.h"

// sim/dynamics/surface.py::_MIN_AXIS_TILT: below this the hull axis is taken as vertical when
// projecting onto a cross-section (the law's own guard against 1/0).
static const Real kMinAxisTilt = 1e-9;
// sim/dynamics/surface.py::HullQuadrature.inv_rho: 1 / max(rho, 1e-300), the caps' end nodes have
// rho > 0 but the guard is the law's.
static const Real kMinRho = 1e-300;

// --- propeller emergence --------------------------------------------------------------------

// sim/dynamics/surface.py::disc_submerged_fraction: (theta - sin theta) / (2 pi),
// theta = 2 arccos(-h/R), h/R clipped to [-1, 1].
Real auvsim_disc_submerged_fraction(Real h_over_R) {
  const Real x = fmin(1.0, fmax(-1.0, h_over_R));
  const Real theta = 2.0 * acos(-x);
  return (theta - sin(theta)) / (2.0 * AUVSIM_PI);
}

// sim/dynamics/surface.py::_smoothstep: C1 step from 0 at s <= 0 to 1 at s >= 1 (3 s^2 - 2 s^3).
static Real smoothstep(Real s) {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * (3.0 - 2.0 * s);
}

// sim/dynamics/surface.py::ventilation_factor: 1 above onset, ventilated_thrust_ratio below full.
Real auvsim_ventilation_factor(Real h_over_R, const Ventilation* v) {
  const Real s = (v->onset_h_over_R - h_over_R) / (v->onset_h_over_R - v->full_h_over_R);
  return 1.0 - (1.0 - v->ventilated_thrust_ratio) * smoothstep(s);
}

// sim/dynamics/surface.py::emergence_factor: the disc-area law, times the ventilation factor when
// `ventilation` is not NULL.
Real auvsim_emergence_factor(Real h_over_R, const Ventilation* ventilation) {
  Real f = auvsim_disc_submerged_fraction(h_over_R);
  if (ventilation) f *= auvsim_ventilation_factor(h_over_R, ventilation);
  return f;
}

// sim/dynamics/surface.py::SurfaceModel.thrust_scale: per-thruster factor; returns 0 (Python's None,
// all 1) when every propeller is deep enough to be unaffected.
static int thrust_scale(Real out[AUVSIM_NTHRUSTER], const SurfaceModel* sm, Real depth0,
                        const Real down[3]) {
  int affected = 0;
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    const Real* site = sm->thruster_positions[i];
    const Real h = depth0 + down[0] * site[0] + down[1] * site[1] + down[2] * site[2];
    if (h < sm->deep_m[i]) {
      affected = 1;
      out[i] = auvsim_emergence_factor(h / sm->propeller_radii[i], sm->vent);
    } else {
      out[i] = 1.0;
    }
  }
  return affected;
}

// --- the hull cut by the surface --------------------------------------------------------------

// sim/dynamics/surface.py::Immersion; beam points into the caller's scratch.
typedef struct {
  Real volume;
  Real centroid[3];
  Real* beam;
} Immersion;

// sim/dynamics/surface.py::hull_immersion: the capsule below a horizontal free surface. Each
// cross-section is cut along a straight line at in-plane distance h / sqrt(1 - a_z^2) from
// its centre; its submerged area is rho^2 (arccos(-t) + t sqrt(1 - t^2)), its first moment
// (2/3) rho^3 (1 - t^2)^(3/2) along the section's steepest-descent direction.
// scratch: 3 n mjtNums.
static void hull_immersion(Immersion* out, const SurfaceModel* sm, const Real down[3],
                           Real centre_depth_m, Real beam_smoothing, Real* scratch) {
  const Quadrature* q = &sm->quadrature;
  const CapsuleConfig* c = &sm->capsule;
  const int n = q->n;
  Real* chord = scratch;       // half-chord over rho
  Real* area_w = scratch + n;  // w_j times the submerged area
  Real* beam = scratch + 2 * n;

  const Real a_z = down[0] * c->axis[0] + down[1] * c->axis[1] + down[2] * c->axis[2];
  const Real k = sqrt(fmax(1.0 - a_z * a_z, kMinAxisTilt * kMinAxisTilt));
  Real volume = 0.0;
  for (int j = 0; j < n; j++) {
    const Real rho = q->rho[j];
    const Real inv_rho = 1.0 / fmax(rho, kMinRho);
    Real t = (centre_depth_m + a_z * q->s[j]) * inv_rho / k;
    t = fmin(fmax(t, -1.0), 1.0);
    chord[j] = sqrt(1.0 - t * t);
    const Real w_rho2 = q->w[j] * rho * rho;
    area_w[j] = w_rho2 * (acos(-t) + t * chord[j]);
    volume += area_w[j];
  }
  out->volume = volume;
  if (volume > 0.0) {
    Real moment = 0.0;
    Real pa[3] = {0.0, 0.0, 0.0};  // points^T area_w
    for (int j = 0; j < n; j++) {
      const Real w_rho3_23 = (2.0 / 3.0) * q->w[j] * pow(q->rho[j], 3);
      moment += w_rho3_23 * (chord[j] * chord[j] * chord[j]);
      for (int i = 0; i < 3; i++) pa[i] += q->points[3 * j + i] * area_w[j];
    }
    for (int i = 0; i < 3; i++) {
      const Real e_down = (down[i] - a_z * c->axis[i]) / k;
      out->centroid[i] = (pa[i] + moment * e_down) / volume;
    }
  } else {
    for (int i = 0; i < 3; i++) out->centroid[i] = c->centre[i];
  }
  // Waterline beam 2 rho sqrt(1 - t^2), blended to zero (C1) where chord/diameter < smoothing.
  const Real inv_smoothing = 1.0 / beam_smoothing;
  for (int j = 0; j < n; j++) {
    const Real y = fmin(chord[j] * inv_smoothing, 1.0);
    beam[j] = 2.0 * q->rho[j] * chord[j] * (y * y * (3.0 - 2.0 * y));
  }
  out->beam = beam;
}

// sim/dynamics/surface.py::SurfaceModel.immersion: returns 0 (None) while the hull is fully submerged.
static int immersion(Immersion* out, const SurfaceModel* sm, Real depth0, const Real down[3],
                     Real* scratch) {
  const Real* c0 = sm->capsule.centre;
  const Real* axis = sm->capsule.axis;
  const Real centre_depth = depth0 + down[0] * c0[0] + down[1] * c0[1] + down[2] * c0[2];
  const Real a_z = down[0] * axis[0] + down[1] * axis[1] + down[2] * axis[2];
  const Real top = centre_depth - fabs(a_z) * sm->capsule.half_length - sm->capsule.radius;
  if (top >= 0.0) return 0;
  hull_immersion(out, sm, down, centre_depth, sm->beam_smoothing, scratch);
  return 1;
}

// sim/dynamics/surface.py::SurfaceModel.damping_wrench: each cross-section j feels the NED vertical
// force -tau rho g b_j w_j v_z,j, v_z,j = (v + omega x r_j) . down. Returns 0 (None) when
// no strip pierces the surface.
static int damping_wrench(Real out[6], const SurfaceModel* sm, const Immersion* imm,
                          const Real down[3], const Real nu[6]) {
  const Quadrature* q = &sm->quadrature;
  int any = 0;
  for (int j = 0; j < q->n && !any; j++) any = (sm->tau_rho_g * q->w[j]) * imm->beam[j] != 0.0;
  if (!any) return 0;
  const Real u = nu[0], v = nu[1], w = nu[2], p = nu[3], qq = nu[4], r = nu[5];
  const Real d0 = down[0], d1 = down[1], d2 = down[2];
  // (omega x r_j) . down = r_j . (down x omega)
  const Real dxo[3] = {d1 * r - d2 * qq, d2 * p - d0 * r, d0 * qq - d1 * p};
  const Real v_down = u * d0 + v * d1 + w * d2;
  Real F = 0.0, m[3] = {0.0, 0.0, 0.0};
  for (int j = 0; j < q->n; j++) {
    const Real* rj = q->points + 3 * j;
    const Real c = (sm->tau_rho_g * q->w[j]) * imm->beam[j];  // N s/m per node
    const Real vz = v_down + (rj[0] * dxo[0] + rj[1] * dxo[1] + rj[2] * dxo[2]);
    const Real fz = -c * vz;  // along NED down
    F += fz;
    for (int i = 0; i < 3; i++) m[i] += fz * rj[i];
  }
  // sum_j r_j x (fz_j down) = (sum_j fz_j r_j) x down
  out[0] = F * d0;
  out[1] = F * d1;
  out[2] = F * d2;
  out[3] = m[1] * d2 - m[2] * d1;
  out[4] = m[2] * d0 - m[0] * d2;
  out[5] = m[0] * d1 - m[1] * d0;
  return 1;
}

// sim/dynamics/surface.py::SurfaceModel.__call__: (pos_ned, R_ned, nu) -> (thrust_scale, buoyancy,
// wrench), each possibly absent.
void auvsim_surface_call(SurfaceEffects* out, const SurfaceModel* sm, const Real pos_ned[3],
                         const Real R_ned[9], const Real nu[6], Real* scratch) {
  const Real depth0 = pos_ned[2] - sm->surface_z_m;
  const Real down[3] = {R_ned[6], R_ned[7], R_ned[8]};
  const SurfaceSwitches* sw = &sm->switches;
  out->has_scale = sw->emergence != 0.0 ? thrust_scale(out->scale, sm, depth0, down) : 0;
  out->has_buoyancy = out->has_wrench = 0;
  if (sw->buoyancy != 0.0 || sw->damping != 0.0) {
    Immersion imm;
    if (immersion(&imm, sm, depth0, down, scratch)) {
      if (sw->buoyancy != 0.0) {
        const Real frac = imm.volume / sm->volume;
        out->has_buoyancy = 1;
        out->buoyancy.B = sm->B * frac;
        for (int i = 0; i < 3; i++) {
          const Real shift = imm.centroid[i] - sm->capsule.centre[i];
          out->buoyancy.r_B[i] = sm->r_B[i] + shift;
        }
      }
      if (sw->damping != 0.0) {
        out->has_wrench = damping_wrench(out->wrench, sm, &imm, down, nu);
      }
    }
  }
}

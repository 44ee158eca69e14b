// The current at the vehicle: a mirror of sim/dynamics/current.py (Profile.factor,
// water_at, water_in_body), with the same names and in the order Python evaluates it.
//
// c(z, t) = f(z) b(t) in NED; b(t) = b0 + rate (t - t0) within a control sample, from the
// per-sample input block in userdata; f the depth profile of the numerics
// `auvsim.current.*`. The force law takes the water in the body frame: v_c = R^T c and
// R^T c_dot - omega x v_c, with c_dot = f rate + f'(z) z_dot b.

#include "law.h"

// sim/dynamics/current.py::Profile.factor: (f(z), df/dz). Uniform: 1; linear:
// 1 + k (z - z_ref); table: piecewise linear, constant beyond its ends, the slope of the
// piece z lies in (right-continuous at a node).
void auvsim_profile_factor(Real* f, Real* df, const CurrentConfig* c,
                           const CurrentTable* table, Real z) {
  if (c->profile == 1.0) {
    const Real k = c->shear_per_m;
    *f = 1.0 + k * (z - c->z_ref_m);
    *df = k;
    return;
  }
  if (c->profile != 2.0) {
    *f = 1.0;
    *df = 0.0;
    return;
  }
  const int n = table->n;
  const Real* d = table->depths;
  const Real* g = table->factors;
  if (z <= d[0]) {
    *f = g[0];
    *df = 0.0;
    return;
  }
  if (z >= d[n - 1]) {
    *f = g[n - 1];
    *df = 0.0;
    return;
  }
  int i = 0;  // d[i] <= z < d[i + 1], as Python's bisect_right - 1
  while (i + 2 < n && z >= d[i + 1]) i++;
  const Real s = (g[i + 1] - g[i]) / (d[i + 1] - d[i]);
  *f = g[i] + s * (z - d[i]);
  *df = s;
}

// sim/dynamics/current.py::water (water_at, then water_in_body); R body-to-NED, row-major.
void auvsim_water(Water* out, const CurrentConfig* c, const CurrentTable* table,
                  const Real input[AUVSIM_CURRENT_INPUT], Real t, Real z, Real z_dot,
                  const Real R[9], const Real omega[3]) {
  // water_at: b = b0 + rate (t - t0), c = f b, c_dot = f rate + (f' z_dot) b.
  const Real dt = t - input[6];
  const Real b[3] = {input[0] + input[3] * dt, input[1] + input[4] * dt,
                       input[2] + input[5] * dt};
  Real f, df;
  auvsim_profile_factor(&f, &df, c, table, z);
  const Real g = df * z_dot;
  Real cw[3], c_dot[3];
  for (int i = 0; i < 3; i++) {
    cw[i] = f * b[i];
    c_dot[i] = f * input[3 + i] + g * b[i];
  }
  // water_in_body: v_c = R^T c, R^T c_dot - omega x v_c.
  Real vc[3], rc[3];
  for (int j = 0; j < 3; j++) {
    vc[j] = R[j] * cw[0] + R[3 + j] * cw[1] + R[6 + j] * cw[2];
    rc[j] = R[j] * c_dot[0] + R[3 + j] * c_dot[1] + R[6 + j] * c_dot[2];
  }
  const Real p = omega[0], q = omega[1], r = omega[2];
  const Real oxv[3] = {q * vc[2] - r * vc[1], r * vc[0] - p * vc[2], p * vc[1] - q * vc[0]};
  for (int j = 0; j < 3; j++) {
    out->velocity[j] = vc[j];
    out->acceleration[j] = rc[j] - oxv[j];
  }
}

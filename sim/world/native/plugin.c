// The MuJoCo engine plugin `auvsim.hydrodynamics` (mjPLUGIN_PASSIVE): the DUSAUV force law
// of eq. (1) (sim/dynamics/native/law.h) with exact added mass, run inside MuJoCo's smooth dynamics so that plain
// mj_step on a configured model simulates the full vehicle, with no Python callback.
//
// The injection mirrors sim/world/python_physics.py::AUVPhysics._inject. MuJoCo's body mass is a scalar
// and cannot hold M = M_RB + M_A, so at the passive stage (every RK4 stage) the plugin
// computes nu_dot = M^-1 F from the law, maps it onto the free joint's desired qacc, and adds
// to qfrc_passive the amount that makes MuJoCo's smooth dynamics produce exactly that qacc:
//
//     qfrc_passive += M_mj qacc_des + qfrc_bias - qfrc_passive (accumulated so far)
//
// qfrc_bias is not computed yet at this stage (mj_fwdVelocity runs mj_rne after mj_passive),
// so the plugin runs the same mj_rne into scratch. Whatever MuJoCo adds later acts on top,
// through MuJoCo's rigid-body mass matrix only: qfrc_applied and xfrc_applied (which is how
// the interactive viewer's mouse perturbation works), actuator forces, and contacts. A force
// meant to see the added mass goes in through the userdata wrench instead.
//
// Inputs in mjData.userdata, from the instance's `userdata` attribute on: the slots of
// userdata.h (generated from sim/world/plugin.py::USERDATA_SLOTS): a body-frame wrench that
// sees the added mass, a factor on each thruster's loads (1 after a reset) and the current's
// per-sample input block, evaluated at each stage's time and depth (current.c).
//
// Thread safety: no globals and no static mutable buffers. plugin_data holds only model
// structure found at init (addresses, ids) and a pointer to its own mjData; coefficients are
// read from the model at every call; scratch lives on MuJoCo's stack.

#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "plugin.h"

// sim/world/frames.py::FLIP, the diagonal of T: MuJoCo's NWU/FLU are the paper's NED/FRD turned by
// 180 deg about x.
static const mjtNum kFlip[3] = {1.0, -1.0, -1.0};

static int nstate(const mjModel* m, int instance) {
  (void)m, (void)instance;
  return 0;
}

static int init(const mjModel* m, mjData* d, int instance) {
  Instance* inst = (Instance*)mju_malloc(sizeof(Instance));
  if (!inst) {
    mju_warning(AUVSIM_PLUGIN_NAME ": out of memory");
    return -1;
  }
  inst->numeric_adr = NULL;
  char error[512];
  if (!auvsim_instance_init(m, instance, inst, error, sizeof(error))) {
    // MuJoCo turns the -1 into "plugin->init failed"; the warning says why (Python's
    // mujoco raises ValueError with both, at compile time and when an MjData is made).
    mju_warning(AUVSIM_PLUGIN_NAME ": %s", error);
    auvsim_instance_free(inst);
    mju_free(inst);
    return -1;
  }
  inst->d = d;
  d->plugin_data[instance] = (uintptr_t)inst;
  return 0;
}

static void destroy(mjData* d, int instance) {
  Instance* inst = (Instance*)d->plugin_data[instance];
  if (inst) {
    auvsim_instance_free(inst);
    mju_free(inst);
  }
  d->plugin_data[instance] = 0;
}

// mj_resetData zeroes userdata, then calls this: the thrust factors default to 1.
static void reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void)m, (void)plugin_state, (void)instance;
  const Instance* inst = (const Instance*)plugin_data;
  if (!inst) return;
  mjtNum* factor = inst->d->userdata + inst->userdata + AUVSIM_USERDATA_THRUST_FACTOR;
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) factor[i] = 1.0;
}

// The thruster geometry from the sites, as sim/world/python_physics.py::AUVPhysics.__init__ reads it:
// axis = T (site z axis), position = T site_pos, propeller radius = the site's size.
static void thruster_axes(ForceLaw* law, const mjModel* m, const Instance* inst) {
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    mjtNum R_site[9];
    mju_quat2Mat(R_site, m->site_quat + 4 * inst->site[i]);
    for (int k = 0; k < 3; k++) law->thruster_axes[i][k] = kFlip[k] * R_site[3 * k + 2];
  }
}

// sim/world/vehicle_model.py::surface_model: the SurfaceModel of the numerics and the sites.
static void surface_model(SurfaceModel* sm, const mjModel* m, const Instance* inst,
                          const Numbers* c, const ForceLaw* law) {
  const SurfaceConfig* s = &c->surface;
  sm->switches = s->switches;
  sm->ventilation = s->ventilation;
  sm->vent = s->switches.ventilation != 0.0 ? &sm->ventilation : NULL;
  sm->beam_smoothing = s->damping.beam_smoothing;
  sm->surface_z_m = s->surface_z_m;
  // A thruster deeper than onset * R has all its thrust (SurfaceModel.__post_init__).
  mjtNum onset = 1.0;
  if (sm->vent) onset = fmax(onset, sm->vent->onset_h_over_R);
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    const int sid = inst->site[i];
    for (int k = 0; k < 3; k++) sm->thruster_positions[i][k] = kFlip[k] * m->site_pos[3 * sid + k];
    sm->propeller_radii[i] = m->site_size[3 * sid];
    sm->deep_m[i] = onset * sm->propeller_radii[i];
  }
  sm->capsule = s->capsule;
  auvsim_read_quadrature(m, inst, &sm->quadrature);
  sm->volume = s->quadrature.volume;
  sm->B = law->B;
  for (int k = 0; k < 3; k++) sm->r_B[k] = law->r_B[k];
  sm->tau_rho_g = s->damping.time_constant_s * c->constants.rho * c->constants.g;
}

// sim/world/python_physics.py::AUVPhysics._propeller_speed: the rotor-lag state when there is one, else
// the command (the force law saturates it).
static void propeller_speed(mjtNum n[AUVSIM_NTHRUSTER], const mjData* d, const Instance* inst) {
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    n[i] = inst->actadr[i] >= 0 ? d->act[inst->actadr[i]] : d->ctrl[inst->ctrladr[i]];
  }
}

// sim/world/python_physics.py::AUVPhysics._inject, at the passive stage.
static void compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  (void)capability_bit;
  const Instance* inst = (const Instance*)d->plugin_data[instance];
  Numbers c;
  auvsim_read_numbers(m, inst, &c);
  ForceLaw law;
  if (!auvsim_force_law(&law, &c)) {
    // Only reachable with per-simulation values that init never saw (Batch).
    mju_error(AUVSIM_PLUGIN_NAME ": the inertia matrix M is singular");
    return;
  }
  thruster_axes(&law, m, inst);
  const mjtNum* userdata = d->userdata + inst->userdata;

  const int a = inst->dofadr;
  const mjtNum* R = d->xmat + 9 * inst->body;  // body FLU -> world NWU, row-major
  const mjtNum* qvel = d->qvel + a;
  const mjtNum vx = qvel[0], vy = qvel[1], vz = qvel[2];
  const mjtNum wx = qvel[3], wy = qvel[4], wz = qvel[5];
  const mjtNum bx = R[0] * vx + R[3] * vy + R[6] * vz;  // world velocity into the body frame
  const mjtNum by = R[1] * vx + R[4] * vy + R[7] * vz;
  const mjtNum bz = R[2] * vx + R[5] * vy + R[8] * vz;
  const mjtNum nu[6] = {bx, -by, -bz, wx, -wy, -wz};  // FLU -> FRD
  mjtNum R_ned[9];  // frames.rotation_ned_from_mj: T R T
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) R_ned[3 * i + j] = R[3 * i + j] * (kFlip[i] * kFlip[j]);
  }

  mj_markStack(d);
  const int nv = (int)m->nv;
  mjtNum* qacc = mj_stackAllocNum(d, nv);
  mjtNum* res = mj_stackAllocNum(d, nv);
  mjtNum* bias = mj_stackAllocNum(d, nv);

  // The wrench input plus the surface's; the thrust factors times the emergence factors.
  mjtNum wrench[6], thrust_scale[AUVSIM_NTHRUSTER];
  for (int i = 0; i < 6; i++) wrench[i] = userdata[AUVSIM_USERDATA_WRENCH + i];
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    thrust_scale[i] = userdata[AUVSIM_USERDATA_THRUST_FACTOR + i];
  }
  // The current at the stage's time and depth (AUVPhysics._inject: current_input set).
  const mjtNum* current = userdata + AUVSIM_USERDATA_CURRENT;
  int has_water = 0;
  for (int i = 0; i < 6; i++) has_water |= current[i] != 0.0;
  Water water;
  mjtNum nu_r[6];
  for (int i = 0; i < 6; i++) nu_r[i] = nu[i];
  if (has_water) {
    CurrentTable table;
    auvsim_read_current_table(m, inst, &table);
    const mjtNum z = kFlip[2] * d->xpos[3 * inst->body + 2];  // NED depth of the origin
    const mjtNum z_dot = kFlip[2] * vz;                        // world velocity, NWU -> NED
    const mjtNum omega[3] = {nu[3], nu[4], nu[5]};
    auvsim_water(&water, &c.current, &table, current, d->time, z, z_dot, R_ned, omega);
    for (int i = 0; i < 3; i++) nu_r[i] = nu[i] - water.velocity[i];
  }

  const Buoyancy* buoyancy = NULL;
  SurfaceEffects effects;
  const SurfaceSwitches* sw = &c.surface.switches;
  if (sw->emergence != 0.0 || sw->buoyancy != 0.0 || sw->damping != 0.0) {
    SurfaceModel sm;
    surface_model(&sm, m, inst, &c, &law);
    const mjtNum* xpos = d->xpos + 3 * inst->body;
    const mjtNum pos[3] = {kFlip[0] * xpos[0], kFlip[1] * xpos[1], kFlip[2] * xpos[2]};
    mjtNum* scratch = mj_stackAllocNum(d, 3 * sm.quadrature.n);
    auvsim_surface_call(&effects, &sm, pos, R_ned, nu_r, scratch);
    if (effects.has_scale) {
      for (int i = 0; i < AUVSIM_NTHRUSTER; i++) thrust_scale[i] *= effects.scale[i];
    }
    if (effects.has_buoyancy) buoyancy = &effects.buoyancy;
    if (effects.has_wrench) {
      for (int i = 0; i < 6; i++) wrench[i] += effects.wrench[i];
    }
  }

  mjtNum n[AUVSIM_NTHRUSTER], nd[6];
  propeller_speed(n, d, inst);
  auvsim_body_acceleration(nd, &law, nu, R_ned, n, wrench, thrust_scale, buoyancy,
                           has_water ? &water : NULL);

  // qacc of the free joint: world-frame d/dt(R v) = R (v_dot + om x v); body-frame om_dot.
  const mjtNum ax = nd[0] + (wy * bz - wz * by);
  const mjtNum ay = -nd[1] + (wz * bx - wx * bz);
  const mjtNum az = -nd[2] + (wx * by - wy * bx);
  for (int i = 0; i < nv; i++) qacc[i] = 0.0;
  qacc[a] = R[0] * ax + R[1] * ay + R[2] * az;
  qacc[a + 1] = R[3] * ax + R[4] * ay + R[5] * az;
  qacc[a + 2] = R[6] * ax + R[7] * ay + R[8] * az;
  qacc[a + 3] = nd[3];
  qacc[a + 4] = -nd[4];
  qacc[a + 5] = -nd[5];

  // The vehicle is alone in its tree (checked at init), so its rows of M_mj qacc involve
  // only its own dofs. Python writes qfrc_applied = (M qacc - qfrc_passive) + qfrc_bias;
  // the same sum, added to qfrc_passive, gives MuJoCo the same qfrc_smooth.
  mj_mulM(m, d, res, qacc);
  mj_rne(m, d, 0, bias);
  for (int i = a; i < a + 6; i++) {
    d->qfrc_passive[i] += (res[i] - d->qfrc_passive[i]) + bias[i];
  }
  mj_freeStack(d);
}

mjPLUGIN_LIB_INIT(auvsim_hydrodynamics) {
  // Read-only: the attribute names of every instance.
  static const char* const attributes[] = {"body", "actuators", "userdata"};
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = AUVSIM_PLUGIN_NAME;
  plugin.capabilityflags |= mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(attributes) / sizeof(attributes[0]);
  plugin.attributes = attributes;
  plugin.nstate = nstate;
  plugin.init = init;
  plugin.destroy = destroy;
  plugin.reset = reset;
  plugin.compute = compute;
  mjp_registerPlugin(&plugin);
}

// The MuJoCo engine plugin `auvsim.fossen` (mjPLUGIN_PASSIVE): Fossen's matrix model, the
// `fossen` force-law family (sim/dynamics/native/fossen.h), with the exact added-mass
// injection, run inside MuJoCo's smooth dynamics so that plain mj_step on a configured model
// simulates a `fossen` vehicle with no Python callback. It mirrors
// sim/world/fossen_physics.py::FossenPhysics, as `auvsim.hydrodynamics` (plugin.c) mirrors
// the paper's Python path; the two plugins share the library and nothing else, so the paper's
// plugin is untouched by this one.
//
// The injection (FossenPhysics._inject), at the passive stage of every RK4 stage: nu_dot =
// M^-1 F of Fossen's model, mapped onto the free joint's desired qacc, and
//
//     qfrc_passive += M_mj qacc_des + qfrc_bias - qfrc_passive (accumulated so far)
//
// with qfrc_bias from mj_rne into scratch (MuJoCo computes its own only after mj_passive).
// Python writes the same sum into qfrc_applied at the control callback; MuJoCo's
// qfrc_passive - qfrc_bias + qfrc_applied then holds the same value. What MuJoCo adds later
// (qfrc_applied, xfrc_applied, actuator forces, contacts) acts on top through its
// rigid-body mass only; a force that must see the added mass goes in as the userdata wrench.
//
// Configuration (sim/world/fossen_plugin.py::add_fossen writes it):
//   - the numeric `auvsim_fossen.block`: the law's block (sim/world/fossen_native.py::pack:
//     FossenModel, FossenTerms, the formulation, the hull terms, the K_T thrusters', F fins'
//     and P propellers' positions, axes and coefficients; fossen.h's layout);
//   - the numeric `auvsim_fossen.time_constants_s` (K = K_T + F + P): each actuator's
//     first-order lag or servo (0: none, the command acts at once);
//   - instance attributes `body` (free joint, alone in its tree), `actuators` (the K
//     actuators in the block's order: thrusters, fins, propellers, on sites of that body
//     whose positions and z axes are the block's), `userdata` (the first slot of the input
//     block).
// The numerics' names do not start with `auvsim.`, the paper's plugin's prefix (config.c
// refuses an `auvsim.*` numeric it does not know).
//
// Inputs: each actuator's ctrl is its command, held over the step: a thruster's the thrust it
// is told to give (N), a fin's its angle (rad), a propeller's its speed (rev/s); each clamped
// to its ctrlrange when limited, as MuJoCo clamps controls (a fin's and a propeller's are not:
// their servos clamp their positions, not their commands, FossenPhysics' thrust_actuators).
// mjData.userdata, from `userdata` on, holds the slots of fossen_userdata.h (generated from
// sim/world/fossen_plugin.py::USERDATA_SLOTS): a body-frame wrench that sees the added mass
// and a uniform NED current c(t) = b + rate (t - t0), in the law's current frame. Both are
// zero after mj_resetData: no wrench, still water.
//
// The actuators' state is the plugin state, K + 1 mjtNums: the states f0 acting at time t0
// (s), then t0. At a stage at time t a thruster's thrust is its lag's exact response to the
// held command, f = f_cmd + (f0 - f_cmd) exp(-(t - t0) / tau) (f_cmd where tau = 0), a fin's
// or a propeller's position the clamped exact servo response clamp(f_cmd + (clamp(f0) -
// f_cmd) exp(-(t - t0) / tau)) (fossen.c's auvsim_fossen_actuator_states); after each step
// `advance` moves the state to the step's end, f0 = f(t_end), t0 = t_end, as
// FossenPhysics.step does. mj_resetData zeroes it (no thrust at t = 0, FossenPhysics'
// start); it is part of mjSTATE_FULLPHYSICS (mj_getState, mujoco.rollout).
//
// Thread safety: no globals and no static mutable buffers. plugin_data holds the model's
// structure found at init and the law built from the block's values, rebuilt whenever the
// model's block differs from the values it was built from (so per-simulation values of a
// mujoco.batch.Batch are honoured); scratch lives on MuJoCo's stack.

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "fossen.h"
#include "fossen_userdata.h"

#define AUVSIM_FOSSEN_PLUGIN_NAME "auvsim.fossen"

_Static_assert(_Generic((mjtNum)0, Real: 1, default: 0), "mjtNum must be the law's Real");

static const char kBlock[] = "auvsim_fossen.block";
static const char kTimeConstants[] = "auvsim_fossen.time_constants_s";

// The block's actuator geometry against the sites: sim/dynamics/fossen_data.py's
// MJCF_MATCH_RTOL and MJCF_MATCH_ATOL, with which the loader holds the TOML to the MJCF (a
// site's compiled position and axis differ from the TOML's decimals by rounding only).
static const mjtNum kGeometryRtol = 1e-9;
static const mjtNum kGeometryAtol = 1e-12;

// sim/world/frames.py::FLIP, the diagonal of T: MuJoCo's NWU/FLU are NED/FRD turned by
// 180 deg about x.
static const mjtNum kFlip[3] = {1.0, -1.0, -1.0};

// Structure cached at init, and the law of the block's values (rebuilt when they change).
typedef struct {
  int body, dofadr;
  int K;                // the actuators, K_T + F + P
  int K_T, F, P, S;     // the block's counts (fossen.h)
  int userdata;         // first slot of the input block in d->userdata
  int block_adr, block_n, tau_adr;
  int* actuator;        // K actuator ids, in the block's order
  FossenLaw* law;       // auvsim_fossen_law of `block`
  mjtNum* block;        // the values `law` was built from (block_n)
  // The lag's decay factors exp(-(t - t0) / tau) (K) last evaluated, and their (t, t0, tau):
  // an RK4 step evaluates each t but its start twice (its two midpoints; its last stage and
  // `advance`).
  mjtNum* decay;
  mjtNum* decay_tau;
  mjtNum decay_t, decay_t0;
  int decay_valid;
} Instance;

#define FAIL(...)                            \
  do {                                       \
    snprintf(error, error_sz, __VA_ARGS__);  \
    return 0;                                \
  } while (0)

// sim/world/fossen_native.py::_STATUS, the words of fossen.h's status codes.
static const char* status_words(int status) {
  switch (status) {
    case AUVSIM_FOSSEN_BAD_SIZE:
      return "the block's size does not match its thruster count K";
    case AUVSIM_FOSSEN_TOO_MANY:
      return "more fins, propellers or cross-flow stations than the native law holds";
    case AUVSIM_FOSSEN_NOT_FINITE:
      return "a value of the block is not finite";
    case AUVSIM_FOSSEN_BAD_SWITCH:
      return "a switch is neither 0 nor 1";
    case AUVSIM_FOSSEN_NOT_SYMMETRIC:
      return "M = M_RB + M_A is not exactly symmetric (its Cholesky factor would not be M's)";
    case AUVSIM_FOSSEN_NOT_POSITIVE_DEFINITE:
      return "M = M_RB + M_A is not positive definite";
    default:
      return "the law cannot be built";
  }
}

static const char* attribute(const mjModel* m, int instance, const char* key) {
  const char* value = mj_getPluginConfig(m, instance, key);
  return value && value[0] ? value : NULL;
}

// The number of space-separated names in `text`.
static int count_names(const char* text) {
  int n = 0;
  for (const char* c = text; *c;) {
    while (*c == ' ') c++;
    if (!*c) break;
    n++;
    while (*c && *c != ' ') c++;
  }
  return n;
}

static int close_to(mjtNum a, mjtNum b) {
  return fabs(a - b) <= kGeometryAtol + kGeometryRtol * fabs(b);
}

// Where actuator i's position and axis are in the block: a thruster's in the positions and
// axes tables, a fin's or a propeller's at the start of its record (fossen.h).
static void actuator_geometry(const mjtNum** position, const mjtNum** axis,
                              const Instance* inst, const mjtNum* block, int i) {
  const mjtNum* thrusters = block + AUVSIM_FOSSEN_THRUSTERS;
  const mjtNum* fins = thrusters + 6 * inst->K_T;
  const mjtNum* props = fins + AUVSIM_FOSSEN_FIN_SIZE * inst->F;
  if (i < inst->K_T) {
    *position = thrusters + 3 * i;
    *axis = thrusters + 3 * inst->K_T + 3 * i;
    return;
  }
  const int j = i - inst->K_T;
  const mjtNum* record = j < inst->F ? fins + AUVSIM_FOSSEN_FIN_SIZE * j
                                     : props + AUVSIM_FOSSEN_PROPELLER_SIZE * (j - inst->F);
  *position = record;
  *axis = record + 3;
}

static const char* actuator_kind(const Instance* inst, int i) {
  return i < inst->K_T ? "thruster" : i < inst->K_T + inst->F ? "fin" : "propeller";
}

// The law of the model's block into inst->law, and the block's actuators against the sites.
static int build_law(const mjModel* m, Instance* inst, char* error, int error_sz) {
  const mjtNum* block = m->numeric_data + inst->block_adr;
  const int status = auvsim_fossen_law(inst->law, block, inst->block_n);
  if (status != AUVSIM_FOSSEN_OK) FAIL("numeric '%s': %s", kBlock, status_words(status));
  if (inst->law->K != inst->K_T || inst->law->F != inst->F || inst->law->P != inst->P ||
      inst->law->cross_flow.S != inst->S) {
    FAIL("numeric '%s': its counts of thrusters, fins, propellers or stations changed",
         kBlock);
  }
  for (int i = 0; i < inst->K; i++) {
    const int a = inst->actuator[i];
    const int site = m->actuator_trnid[2 * a];
    const mjtNum *position, *axes;
    actuator_geometry(&position, &axes, inst, block, i);
    mjtNum R_site[9];
    mju_quat2Mat(R_site, m->site_quat + 4 * site);
    for (int k = 0; k < 3; k++) {
      // FRD position and axis of the site (its z axis), as FossenPhysics' MJCF states them.
      const mjtNum pos = kFlip[k] * m->site_pos[3 * site + k];
      const mjtNum axis = kFlip[k] * R_site[3 * k + 2];
      if (!close_to(pos, position[k]) || !close_to(axis, axes[k])) {
        const int index = i < inst->K_T ? i : i < inst->K_T + inst->F ? i - inst->K_T
                                                                       : i - inst->K_T - inst->F;
        FAIL("numeric '%s': %s %d's position or axis is not that of site '%s' of "
             "actuator '%s'", kBlock, actuator_kind(inst, i), index,
             mj_id2name(m, mjOBJ_SITE, site), mj_id2name(m, mjOBJ_ACTUATOR, a));
      }
    }
  }
  memcpy(inst->block, block, sizeof(mjtNum) * inst->block_n);
  return 1;
}

static int check_numerics(const mjModel* m, Instance* inst, char* error, int error_sz) {
  const int id = mj_name2id(m, mjOBJ_NUMERIC, kBlock);
  if (id < 0) FAIL("missing numeric '%s' (the law's block)", kBlock);
  inst->block_adr = m->numeric_adr[id];
  inst->block_n = m->numeric_size[id];
  const mjtNum* block = m->numeric_data + inst->block_adr;
  if (inst->block_n < AUVSIM_FOSSEN_THRUSTERS) {
    FAIL("numeric '%s' has size %d, expected at least %d (the block's fixed part)", kBlock,
         inst->block_n, AUVSIM_FOSSEN_THRUSTERS);
  }
  // The fins, propellers and stations the block says it has; the thrusters are the rest of
  // attribute 'actuators'.
  const int at[3] = {AUVSIM_FOSSEN_FINS, AUVSIM_FOSSEN_PROPELLERS, AUVSIM_FOSSEN_STATIONS};
  int counts[3];
  for (int i = 0; i < 3; i++) {
    const mjtNum c = block[at[i]];
    if (!(isfinite(c) && c >= 0.0 && c == floor(c) && c <= (mjtNum)inst->block_n)) {
      FAIL("numeric '%s': element %d (a count of fins, propellers or stations) is %g, must "
           "be a whole number >= 0", kBlock, at[i], c);
    }
    counts[i] = (int)c;
  }
  inst->F = counts[0], inst->P = counts[1], inst->S = counts[2];
  inst->K_T = inst->K - inst->F - inst->P;
  if (inst->K_T < 0) {
    FAIL("numeric '%s' is the block of %d fins and %d propellers; attribute 'actuators' "
         "names %d actuators", kBlock, inst->F, inst->P, inst->K);
  }
  const int expected = auvsim_fossen_block_size_of(inst->K_T, inst->F, inst->P, inst->S);
  if (inst->block_n != expected) {
    FAIL("numeric '%s' has size %d, expected %d (the block of %d thrusters, %d fins, %d "
         "propellers and %d stations: one actuator per name of attribute 'actuators')",
         kBlock, inst->block_n, expected, inst->K_T, inst->F, inst->P, inst->S);
  }
  if (block[AUVSIM_FOSSEN_K] != (mjtNum)inst->K_T) {
    if (inst->F || inst->P) {
      FAIL("numeric '%s' is the block of %g thrusters, %d fins and %d propellers; attribute "
           "'actuators' names %d", kBlock, block[AUVSIM_FOSSEN_K], inst->F, inst->P, inst->K);
    }
    FAIL("numeric '%s' is the block of %g thrusters; attribute 'actuators' names %d", kBlock,
         block[AUVSIM_FOSSEN_K], inst->K);
  }
  const int tau = mj_name2id(m, mjOBJ_NUMERIC, kTimeConstants);
  if (tau < 0) FAIL("missing numeric '%s' (each actuator's lag)", kTimeConstants);
  if (m->numeric_size[tau] != inst->K) {
    FAIL("numeric '%s' has size %d, expected %d (one per actuator)", kTimeConstants,
         m->numeric_size[tau], inst->K);
  }
  inst->tau_adr = m->numeric_adr[tau];
  for (int i = 0; i < inst->K; i++) {
    const mjtNum t = m->numeric_data[inst->tau_adr + i];
    if (!(isfinite(t) && t >= 0.0)) {
      FAIL("numeric '%s': element %d is %g, must be finite and >= 0 s", kTimeConstants, i, t);
    }
  }
  inst->law = (FossenLaw*)mju_malloc(auvsim_fossen_law_size(inst->K_T));
  inst->block = (mjtNum*)mju_malloc(sizeof(mjtNum) * inst->block_n);
  inst->decay = (mjtNum*)mju_malloc(sizeof(mjtNum) * (inst->K > 0 ? inst->K : 1));
  inst->decay_tau = (mjtNum*)mju_malloc(sizeof(mjtNum) * (inst->K > 0 ? inst->K : 1));
  if (!inst->law || !inst->block || !inst->decay || !inst->decay_tau) FAIL("out of memory");
  return build_law(m, inst, error, error_sz);
}

static int check_structure(const mjModel* m, int instance, Instance* inst, char* error,
                           int error_sz) {
  const char* body = attribute(m, instance, "body");
  if (!body) FAIL("missing plugin attribute 'body' (the vehicle body's name)");
  inst->body = mj_name2id(m, mjOBJ_BODY, body);
  if (inst->body < 0) FAIL("attribute 'body': no body named '%s'", body);
  const int b = inst->body;
  if (m->body_jntnum[b] < 1 || m->jnt_type[m->body_jntadr[b]] != mjJNT_FREE) {
    FAIL("body '%s' must have a free joint", body);
  }
  // M_mj qacc is exact for the vehicle only if no other dof shares its tree.
  if (m->tree_dofnum[m->body_treeid[b]] != 6) {
    FAIL("body '%s' must be alone in its kinematic tree (its tree has %d dofs, expected 6)",
         body, m->tree_dofnum[m->body_treeid[b]]);
  }
  inst->dofadr = m->jnt_dofadr[m->body_jntadr[b]];

  const char* actuators = attribute(m, instance, "actuators");
  if (!actuators) FAIL("missing plugin attribute 'actuators' (the vehicle's actuators)");
  inst->K = count_names(actuators);
  inst->actuator = (int*)mju_malloc(sizeof(int) * (inst->K > 0 ? inst->K : 1));
  if (!inst->actuator) FAIL("out of memory");
  const char* cursor = actuators;
  for (int i = 0; i < inst->K; i++) {
    char name[256];
    while (*cursor == ' ') cursor++;
    int len = 0;
    while (cursor[len] && cursor[len] != ' ') len++;
    if (len >= (int)sizeof(name)) FAIL("attribute 'actuators': a name is too long");
    memcpy(name, cursor, len);
    name[len] = '\0';
    cursor += len;
    const int a = mj_name2id(m, mjOBJ_ACTUATOR, name);
    if (a < 0) FAIL("attribute 'actuators': no actuator named '%s'", name);
    if (m->actuator_trntype[a] != mjTRN_SITE) {
      FAIL("actuator '%s' must act on a site (the actuator's point and axis)", name);
    }
    if (m->site_bodyid[m->actuator_trnid[2 * a]] != b) {
      FAIL("actuator '%s': its site must belong to body '%s'", name, body);
    }
    if (m->actuator_ctrlnum[a] != 1) FAIL("actuator '%s' must have one control", name);
    // The lag is the plugin's own (solved exactly); MuJoCo's activation would be a second.
    if (m->actuator_dyntype[a] != mjDYN_NONE) {
      FAIL("actuator '%s' must have no dynamics (the plugin's lag is the thruster's)", name);
    }
    inst->actuator[i] = a;
  }

  const char* userdata = attribute(m, instance, "userdata");
  if (!userdata) FAIL("missing plugin attribute 'userdata' (first slot of the input block)");
  char* end = NULL;
  const long adr = strtol(userdata, &end, 10);
  if (*end || adr < 0 || adr + AUVSIM_FOSSEN_USERDATA_SIZE > (long)m->nuserdata) {
    FAIL("attribute 'userdata' = '%s': the %d-slot input block must fit in nuserdata = %ld",
         userdata, AUVSIM_FOSSEN_USERDATA_SIZE, (long)m->nuserdata);
  }
  inst->userdata = (int)adr;

  // mj_passive returns before the plugins when both springs and dampers are disabled.
  if ((m->opt.disableflags & mjDSBL_SPRING) && (m->opt.disableflags & mjDSBL_DAMPER)) {
    FAIL("disabling both springs and dampers skips MuJoCo's passive stage, where the force "
         "law runs");
  }
  return 1;
}

static void free_instance(Instance* inst) {
  mju_free(inst->actuator);
  mju_free(inst->law);
  mju_free(inst->block);
  mju_free(inst->decay);
  mju_free(inst->decay_tau);
  mju_free(inst);
}

// K + 1: the actuators' states and their time (K from the attribute: init checks the rest).
static int nstate(const mjModel* m, int instance) {
  const char* actuators = attribute(m, instance, "actuators");
  return actuators ? count_names(actuators) + 1 : 1;
}

static void zero_state(mjtNum* state, int n) {
  for (int i = 0; i < n; i++) state[i] = 0.0;
}

static int init(const mjModel* m, mjData* d, int instance) {
  Instance* inst = (Instance*)mju_malloc(sizeof(Instance));
  if (!inst) {
    mju_warning(AUVSIM_FOSSEN_PLUGIN_NAME ": out of memory");
    return -1;
  }
  memset(inst, 0, sizeof(Instance));
  char error[512] = "";
  int ok = mj_version() == mjVERSION_HEADER;
  if (!ok) {
    snprintf(error, sizeof(error), "built against MuJoCo %d but running with %d: rebuild the "
             "plugin", mjVERSION_HEADER, mj_version());
  }
  ok = ok && check_structure(m, instance, inst, error, sizeof(error)) &&
       check_numerics(m, inst, error, sizeof(error));
  if (!ok) {
    // MuJoCo turns the -1 into "plugin->init failed"; the warning says why (Python's
    // mujoco raises ValueError with both at compile time).
    mju_warning(AUVSIM_FOSSEN_PLUGIN_NAME ": %s", error);
    free_instance(inst);
    return -1;
  }
  zero_state(d->plugin_state + m->plugin_stateadr[instance], m->plugin_statenum[instance]);
  d->plugin_data[instance] = (uintptr_t)inst;
  return 0;
}

static void destroy(mjData* d, int instance) {
  Instance* inst = (Instance*)d->plugin_data[instance];
  if (inst) free_instance(inst);
  d->plugin_data[instance] = 0;
}

// mj_resetData keeps the plugin state: the lag starts again from no thrust at t = 0.
static void reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void)plugin_data;
  zero_state(plugin_state, m->plugin_statenum[instance]);
}

// The law of the model's block now: rebuilt only when its values changed (a Batch's
// per-simulation values, or a model edited between steps).
static const FossenLaw* current_law(const mjModel* m, Instance* inst) {
  const mjtNum* block = m->numeric_data + inst->block_adr;
  if (memcmp(block, inst->block, sizeof(mjtNum) * inst->block_n)) {
    char error[512];
    if (!build_law(m, inst, error, sizeof(error))) {
      mju_error(AUVSIM_FOSSEN_PLUGIN_NAME ": %s", error);
    }
  }
  return inst->law;
}

// FossenPhysics._thrust_at: the actuators' states at time t within the step from the
// state's (f0, t0), the held commands clamped to the actuators' ranges where limited.
// `cmd` is K doubles of scratch.
static void thrust_at(mjtNum* f, mjtNum* cmd, const mjModel* m, const mjData* d,
                      Instance* inst, const FossenLaw* law, const mjtNum* state, mjtNum t) {
  const int K = inst->K;
  const mjtNum* tau = m->numeric_data + inst->tau_adr;
  const mjtNum t0 = state[K];
  // The time constants are read at every call (a Batch may vary them): the factors are
  // evaluated again whenever t, t0 or a tau differs from the cached ones.
  int fresh = inst->decay_valid && inst->decay_t == t && inst->decay_t0 == t0;
  for (int i = 0; i < K && fresh; i++) fresh = inst->decay_tau[i] == tau[i];
  if (!fresh) {
    for (int i = 0; i < K; i++) {
      inst->decay[i] = tau[i] > 0.0 ? exp(-(t - t0) / tau[i]) : 0.0;
      inst->decay_tau[i] = tau[i];
    }
    inst->decay_t = t, inst->decay_t0 = t0, inst->decay_valid = 1;
  }
  for (int i = 0; i < K; i++) {
    const int a = inst->actuator[i];
    cmd[i] = d->ctrl[m->actuator_ctrladr[a]];
    if (m->actuator_ctrllimited[a]) {
      cmd[i] = mju_clip(cmd[i], m->actuator_ctrlrange[2 * a], m->actuator_ctrlrange[2 * a + 1]);
    }
  }
  auvsim_fossen_actuator_states(f, law, state, cmd, tau, inst->decay);
}

// FossenPhysics._inject, at the passive stage.
static void compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  (void)capability_bit;
  Instance* inst = (Instance*)d->plugin_data[instance];
  const FossenLaw* law = current_law(m, inst);
  const mjtNum* state = d->plugin_state + m->plugin_stateadr[instance];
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
  mjtNum* f = mj_stackAllocNum(d, inst->K > 0 ? inst->K : 1);
  mjtNum* cmd = mj_stackAllocNum(d, inst->K > 0 ? inst->K : 1);
  mjtNum* qacc = mj_stackAllocNum(d, nv);
  mjtNum* res = mj_stackAllocNum(d, nv);
  mjtNum* bias = mj_stackAllocNum(d, nv);
  thrust_at(f, cmd, m, d, inst, law, state, d->time);

  // The inputs; zeros (the reset value) are no wrench and still water.
  const mjtNum* wrench = userdata + AUVSIM_FOSSEN_USERDATA_WRENCH;
  const mjtNum* current = userdata + AUVSIM_FOSSEN_USERDATA_CURRENT;
  const mjtNum* rate = current + 3;  // the current's block: b (3), its rate (3), t0
  int has_wrench = 0, has_water = 0, has_rate = 0;
  for (int i = 0; i < 6; i++) has_wrench |= wrench[i] != 0.0;
  for (int i = 0; i < 3; i++) {
    has_water |= current[i] != 0.0;
    has_rate |= rate[i] != 0.0;
  }
  Water water;
  if (has_rate) {
    // FossenPhysics._inject: c = b + rate (t - t0), in the law's current frame.
    const mjtNum elapsed = d->time - current[6];
    mjtNum c[3];
    for (int i = 0; i < 3; i++) c[i] = current[i] + rate[i] * elapsed;
    auvsim_fossen_water_of(&water, law, R_ned, nu, c, rate);
    has_water = 1;
  } else if (has_water) {
    auvsim_fossen_water_of(&water, law, R_ned, nu, current, NULL);
  }
  mjtNum nd[6];
  auvsim_fossen_accelerations(nd, law, R_ned, nu, f, has_water ? &water : NULL,
                              has_wrench ? wrench : NULL);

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

  // The vehicle is alone in its tree (checked at init): its rows of M_mj qacc involve only
  // its own dofs.
  mj_mulM(m, d, res, qacc);
  mj_rne(m, d, 0, bias);
  for (int i = a; i < a + 6; i++) {
    d->qfrc_passive[i] += (res[i] - d->qfrc_passive[i]) + bias[i];
  }
  mj_freeStack(d);
}

// After the step's integration (d->time is the step's end already): the lag's state moves
// to the step's end, as FossenPhysics.step does after each mj_step.
static void advance(const mjModel* m, mjData* d, int instance) {
  Instance* inst = (Instance*)d->plugin_data[instance];
  const FossenLaw* law = current_law(m, inst);
  mjtNum* state = d->plugin_state + m->plugin_stateadr[instance];
  mj_markStack(d);
  mjtNum* f = mj_stackAllocNum(d, inst->K > 0 ? inst->K : 1);
  mjtNum* cmd = mj_stackAllocNum(d, inst->K > 0 ? inst->K : 1);
  thrust_at(f, cmd, m, d, inst, law, state, d->time);
  for (int i = 0; i < inst->K; i++) state[i] = f[i];
  state[inst->K] = d->time;
  mj_freeStack(d);
}

mjPLUGIN_LIB_INIT(auvsim_fossen) {
  // Read-only: the attribute names of every instance.
  static const char* const attributes[] = {"body", "actuators", "userdata"};
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = AUVSIM_FOSSEN_PLUGIN_NAME;
  plugin.capabilityflags |= mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(attributes) / sizeof(attributes[0]);
  plugin.attributes = attributes;
  plugin.nstate = nstate;
  plugin.init = init;
  plugin.destroy = destroy;
  plugin.reset = reset;
  plugin.compute = compute;
  plugin.advance = advance;
  mjp_registerPlugin(&plugin);
}

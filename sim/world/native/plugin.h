// The MuJoCo engine plugin `auvsim.hydrodynamics`: what plugin.c and config.c share.
//
// The plugin runs the force law of sim/dynamics/native/law.h (no MuJoCo in it) inside
// MuJoCo's passive stage. Its configuration is the model's custom numerics `auvsim.<path>`
// (config.c; written by sim/world/plugin.py::add_hydrodynamics); its per-step inputs are a
// block of mjData.userdata whose layout is sim/world/plugin.py::USERDATA, generated into
// userdata.h.

#ifndef AUVSIM_PLUGIN_H_
#define AUVSIM_PLUGIN_H_

#include <mujoco/mujoco.h>

#include "law.h"
#include "userdata.h"

#define AUVSIM_PLUGIN_NAME "auvsim.hydrodynamics"

// The law computes in Real, the plugin hands it MuJoCo's arrays: the two must be one type.
_Static_assert(_Generic((mjtNum)0, Real: 1, default: 0), "mjtNum must be the law's Real");
_Static_assert(AUVSIM_USERDATA_CURRENT_SIZE == AUVSIM_CURRENT_INPUT,
               "the userdata block's current slot must hold the current's input block");

// Structure cached at init (model structure only, never values): plugin_data.
typedef struct {
  mjData* d;  // the mjData this instance belongs to (reset writes its thrust factors)
  int body, dofadr;
  int site[AUVSIM_NTHRUSTER];
  int ctrladr[AUVSIM_NTHRUSTER];
  int actadr[AUVSIM_NTHRUSTER];  // -1: no rotor lag, the command is the propeller speed
  int userdata;                  // first slot of the input block in d->userdata
  int* numeric_adr;              // address in numeric_data of each mjtNum of Numbers
  int node_adr[4];               // addresses of quadrature.s, w, rho, points
  int nnode;
  int table_adr[2];              // addresses of current.depths_m, current.factors
  int ntable;
} Instance;

// config.c: the numerics looked up at init, read at every call.
int auvsim_instance_init(const mjModel* m, int instance, Instance* inst, char* error,
                         int error_sz);
void auvsim_instance_free(Instance* inst);
void auvsim_read_numbers(const mjModel* m, const Instance* inst, Numbers* out);
void auvsim_read_quadrature(const mjModel* m, const Instance* inst, Quadrature* out);
void auvsim_read_current_table(const mjModel* m, const Instance* inst, CurrentTable* out);

#endif  // AUVSIM_PLUGIN_H_

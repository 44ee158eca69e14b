// The `auvsim.fossen` plugin's input block in mjData.userdata, relative to the
// instance's `userdata` attribute. Generated from
// sim/world/fossen_plugin.py::USERDATA_SLOTS by `python -m sim.world.fossen_plugin`:
// do not edit (a test holds it to the Python table).

#ifndef AUVSIM_FOSSEN_USERDATA_H_
#define AUVSIM_FOSSEN_USERDATA_H_

// wrench: body-frame wrench [X, Y, Z, K, M, N] (FRD, N and N m, about the body origin), added
// to F before M^-1, so it sees the added mass (FossenPhysics.external_wrench); zeros (the
// reset value) are none.
#define AUVSIM_FOSSEN_USERDATA_WRENCH 0
#define AUVSIM_FOSSEN_USERDATA_WRENCH_SIZE 6

// current: a uniform, irrotational current c(t) = b + rate (t - t0), the per-sample block of
// sim/dynamics/current.py::sample_inputs: b (NED, m/s; FossenPhysics.current_ned), its rate
// (NED, m/s^2; FossenPhysics.current_rate_ned) and t0 (s; FossenPhysics.current_t0), in the
// law's current frame; zeros (the reset value) are still water.
#define AUVSIM_FOSSEN_USERDATA_CURRENT 6
#define AUVSIM_FOSSEN_USERDATA_CURRENT_SIZE 7

#define AUVSIM_FOSSEN_USERDATA_SIZE 13

#endif  // AUVSIM_FOSSEN_USERDATA_H_

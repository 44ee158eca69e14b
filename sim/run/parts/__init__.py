"""The parts that plug into the loop of sim/run/loop.py: each feature of a run (the current,
the instruments, the faults, the command schedule and guidance, the clearance tracker, the
surface effects) as one object with named stages, built before the loop starts (base.py)."""

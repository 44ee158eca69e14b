"""Lines of a run's printout (`auvsim run`) that read the run's records: what the run's
navigation did (`navigation_summary_line`), beside the paper checks and the warnings."""

from __future__ import annotations

from sim.run.result import RunResult

# Millimetres: the smallest navigation error a tank run resolves is a few centimetres.
_ERROR_DIGITS = 3


def navigation_summary_line(result: RunResult) -> str | None:
    """One line on the run's navigation (`RunResult.navigation`): the largest horizontal
    error of the estimate with its time, the RMS error, and the acoustic fixes used and
    rejected (of those received); None for a run without `[navigation]`."""
    nav = result.navigation
    if nav is None:
        return None
    how = "dead reckoning" if nav.fixes == "none" else f"{nav.fixes} fixes"
    head = (
        f"navigation ({nav.type}, {how}): largest error {nav.max_error_m:.{_ERROR_DIGITS}f} m "
        f"at t = {nav.max_error_t_s:g} s, RMS {nav.rms_error_m:.{_ERROR_DIGITS}f} m"
    )
    if nav.fixes == "none":
        return f"{head}; no fixes"
    used, rejected = nav.counts.get("used", 0), nav.counts.get("rejected", 0)
    received = nav.counts.get("received")
    of = "" if received is None else f" (of {received} received)"
    return f"{head}; fixes used {used}, rejected {rejected}{of}"

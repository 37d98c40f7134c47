"""The error estimate of a fixed-step run (``cosim run --estimate-error``, ``run(..., estimate_error=True)``,
a sweep file's ``[run] estimate_error = true``).

The system is run a second time with the same settings at half the base step (every sampled
component keeps its period: its step multiple doubles), recorded at the same instants (every
``2 N`` half steps for ``--record-every N``). For each recorded Real output ``y``, over the
instants both runs reached:

* ``max_difference`` = max |y_h - y_{h/2}| (in the output's unit), ``range`` = max - min of
  y_{h/2}, ``relative_difference`` = max_difference / range;
* ``estimated_error`` = max_difference * 2^p / (2^p - 1), the Richardson estimate of the largest
  error of the run at ``h`` for a method of order p (p = 1 for the zero-order-hold coupling of
  Jacobi and Gauss-Seidel: the factor is 2), and ``estimated_relative_error`` = it / range.

This is a global error of the whole run (largest over time, relative to the output's range); the
variable-step master's local estimate per communication step is a different quantity. A run of
the variable-step master (``--algorithm variable --estimate-error``) is reported in this same
measure: the run at "half the step" replays its accepted steps, each halved, at half its base step
(``--step-schedule``, no estimate, no rejection), so that it compares with the fixed-step runs.
"""
from __future__ import annotations

import numpy as np

__all__ = ["ORDER", "compare", "estimate_after", "run_with_estimate", "print_estimate",
           "estimate_columns"]

#: the order of the fixed-step coupling (hold extrapolation): the Richardson factor is 2^p / (2^p - 1)
ORDER = 1


def compare(coarse, fine, base_step: float, start_time: float, order: int = ORDER) -> dict:
    """The estimate from the tables of the run at ``base_step`` [s] and the run at half of it
    (:class:`cosim.execution.RunResult`), over the instants both have (module docstring)."""
    half = base_step / 2.0
    kc = np.rint((np.asarray(coarse.time) - start_time) / half).astype(np.int64)
    kf = np.rint((np.asarray(fine.time) - start_time) / half).astype(np.int64)
    common, ic, jf = np.intersect1d(kc, kf, return_indices=True)
    factor = 2.0 ** order / (2.0 ** order - 1.0)
    outputs = {}
    for name in coarse.columns:
        if "." not in name or name not in fine.columns:      # time and the master's step_size are no output
            continue
        yc, yf = np.asarray(coarse[name])[ic], np.asarray(fine[name])[jf]
        if yc.dtype.kind != "f" or not len(yc):
            continue
        diff = float(np.max(np.abs(yc - yf)))
        rng = float(np.max(yf) - np.min(yf))
        rel = diff / rng if rng > 0 else (0.0 if diff == 0 else None)
        outputs[name] = {"max_difference": diff, "range": rng, "relative_difference": rel,
                         "estimated_error": factor * diff,
                         "estimated_relative_error": None if rel is None else factor * rel}
    rated = [(v["estimated_relative_error"], k) for k, v in outputs.items()
             if v["estimated_relative_error"] is not None]
    worst = max(rated) if rated else (None, None)
    return {"base_step": base_step, "half_step": half, "order": order, "richardson_factor": factor,
            "instants_compared": int(len(common)), "end_time_half_step": float(fine.end_time),
            "largest": {"output": worst[1], "estimated_relative_error": worst[0]}, "outputs": outputs}


def estimate_after(ex, result, options: dict) -> dict:
    """Run ``ex``'s system again at half its base step with ``options`` (the options ``ex`` was
    made with), compare, and put the estimate into its record's ``error_estimate``, ``result.info``
    and the run's ``run.json``. The run at half the step is what the algorithm declares
    (:meth:`cosim.algorithm.Algorithm.half_step_options`: the variable-step master replays its
    accepted steps, each halved, :func:`cosim.algorithm.step_control.halved_schedule`)."""
    import tempfile
    from pathlib import Path
    from ..execution import Execution
    from ..provenance import run_record
    rec = ex.record
    every = 2 * rec.record_every if rec.algorithm.uniform_grid else 1      # a non-uniform grid: every point
    fine_options = {**options, "step_size": rec.base_step / 2.0, "start_time": rec.start_time,
                    "stop_time": rec.stop_time, "record_every": every, "output_dir": None,
                    "progress": None, "observers": ()}
    with tempfile.TemporaryDirectory(prefix="cosim-estimate-") as tmp:
        fine_options.update(rec.algorithm.half_step_options(Path(tmp), rec.stop_time))   # the algorithm's own way
        fine = Execution(rec.system, **fine_options).run(raise_errors=True)
    estimate = compare(result, fine, rec.base_step, rec.start_time)
    rec.error_estimate = result.info["error_estimate"] = estimate
    if rec.output_dir is not None:
        from ..observer.run_record import write_run_json
        write_run_json(rec.output_dir, run_record(rec, result.end_time))
    return estimate


def run_with_estimate(system, raise_errors: bool = True, **options):
    """:func:`cosim.run` with the estimate (``result.info["error_estimate"]``) of a completed or
    terminated run."""
    from ..execution import Execution
    ex = Execution(system, **options)
    result = ex.run(raise_errors=raise_errors)
    if result.status in ("completed", "terminated"):
        estimate_after(ex, result, options)
    return result


def print_estimate(estimate: dict, quiet: bool = False, limit: int = 12) -> None:
    """The estimate in the ``cosim run`` summary: the largest, then each output (``limit`` lines)."""
    worst = estimate["largest"]
    head = (f"error estimate (against a run at {estimate['half_step']:g} s, Richardson factor "
            f"{estimate['richardson_factor']:g}): ")
    if worst["output"] is None:
        print(head + "no Real output to compare")
        return
    print(head + f"largest {worst['output']} {worst['estimated_relative_error']:.3g} of its range")
    if quiet:
        return
    rows = sorted(estimate["outputs"].items(), key=lambda kv: -(kv[1]["estimated_relative_error"] or 0.0))
    for name, v in rows[:limit]:
        rel = "-" if v["relative_difference"] is None else f"{v['relative_difference']:.3g}"
        est = "-" if v["estimated_relative_error"] is None else f"{v['estimated_relative_error']:.3g}"
        print(f"  {name}: difference {v['max_difference']:.3g} ({rel} of range {v['range']:.3g}), "
              f"estimated error {v['estimated_error']:.3g} ({est} of range)")
    if len(rows) > limit:
        print(f"  ... and {len(rows) - limit} more in run.json")


def estimate_columns(info: dict) -> dict:
    """A sweep's result columns of the estimate: ``error_estimate.<output>`` (estimated error relative
    to the output's range) for each output; empty without an estimate."""
    estimate = info.get("error_estimate") or {}
    return {f"error_estimate.{k}": v["estimated_relative_error"] for k, v in estimate.get("outputs", {}).items()}

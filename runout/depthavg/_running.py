"""Running :class:`~runout.depthavg.DepthAveragedFlow`: steps, output times, progress,
stop at rest and the report of a blow-up (mixed into it)."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

import numba
import numpy as np

from runout.constants import GRAVITY
from runout.depthavg import _driver as drv
from runout.depthavg._layout import PAD
from runout.depthavg.errors import InstabilityError
from runout.flowmodel import check_run_until, next_output_time

__all__ = ["RunMixin"]

STEP_BUDGET = 256
"""Steps per compiled call of the time loop (between progress updates)."""

_NO_SENTINELS = np.zeros((0, 2), dtype=np.int64)  # no watched cells (see _run_steps)


class RunMixin:
    """``run_one_step``, ``run_until`` and the compiled time loop's driver."""

    def run_one_step(self, dt: float) -> None:
        """Advance by ``dt`` seconds, sub-stepping as the CFL condition needs."""
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite time >= 0 s, got {dt!r}")
        self._sync_in()
        self._advance(self._time + dt, stop_at_rest=False)
        self._write_fields()

    def run_until(
        self,
        t_end: float,
        output_interval: float | None = None,
        callback: Callable[[RunMixin], object] | None = None,
        progress: bool | None = None,
        stop_at_rest: bool = True,
    ) -> float:
        """Run until ``t_end`` (s) or until everything has come to rest.

        Parameters
        ----------
        t_end : float
            End time (s), >= the current time.
        output_interval : float, optional
            Interval (s) of the output times ``k · output_interval`` at which
            ``callback`` is called (hit exactly).
        callback : callable, optional
            ``callback(flow)`` at the start, at every output time and at the end
            (also an early end at rest); the grid fields are up to date when it runs.
            An exception raised by the callback stops the run and propagates.
        progress : bool, optional
            Show a tqdm progress bar; default: when stderr is a terminal.
        stop_at_rest : bool
            End early once all material is at rest and no inflow is pending.

        Returns
        -------
        float
            The time reached.
        """
        check_run_until(self._time, t_end, output_interval)
        self._sync_in()
        self._write_fields()
        if callback is not None:
            callback(self)
        show = sys.stderr.isatty() if progress is None else bool(progress)
        bar = None
        if show:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=float(t_end - self._time),
                unit="s",
                desc="runout",
                leave=False,
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}{postfix}]",
            )
        start = self._time
        last_called = self._time
        try:
            while self._time < t_end:
                target = next_output_time(self._time, t_end, output_interval)
                status = self._advance(target, stop_at_rest, bar=bar, start=start)
                if status == drv.AT_REST:
                    break
                if output_interval is not None and self._time < t_end and callback is not None:
                    self._write_fields()
                    callback(self)
                    last_called = self._time
        finally:
            if bar is not None:
                bar.close()
        self._write_fields()
        self._grid.at_node["deposit__thickness"][:] = self._grid.at_node["flow__thickness"]
        if callback is not None and self._time != last_called:
            callback(self)
        return self._time

    def _run_steps(
        self,
        max_steps: int,
        target: float,
        stop_at_rest: bool = False,
        sentinels: np.ndarray | None = None,
    ) -> int:
        """Take at most ``max_steps`` steps towards ``target`` (the last one clipped to it).

        For a driver that looks at the state between steps (the continuum–DEM coupling):
        the steps are those :meth:`run_until` takes to the same targets, the grid fields
        are neither re-read nor written (call ``_sync_in`` before the first call and
        ``_write_fields`` when they are needed). ``sentinels``: cells ``(row, column)``
        of the padded arrays; the call also ends after the first step that leaves
        material in one of them. Returns the driver's status (``AT_REST`` when
        ``stop_at_rest`` and everything came to rest, ``SENTINEL`` when a sentinel cell
        was reached).
        """
        return self._advance(target, stop_at_rest, budget=max_steps, sentinels=sentinels)

    def _advance(
        self,
        target: float,
        stop_at_rest: bool,
        bar=None,
        start: float = 0.0,
        budget: int | None = None,
        sentinels: np.ndarray | None = None,
    ) -> int:
        grid = self._grid
        if sentinels is None:
            sentinels = _NO_SENTINELS
        inflow = self._inflow_arrays()
        previous = numba.get_num_threads()
        if self.threads is not None:
            numba.set_num_threads(min(int(self.threads), numba.config.NUMBA_NUM_THREADS))
        settings = np.array(
            drv.Settings(
                dx=grid.dx,
                dy=grid.dy,
                g=GRAVITY,
                cfl=self.cfl,
                thr=self.wet_threshold,
                theta=self.limiter_theta,
                fixed_dt=self.fixed_dt or 0.0,
                rho=self.rheology.density,
                arrival=self.arrival_threshold,
                rest_speed=self.rest_speed if stop_at_rest else -1.0,
                entrainment=self.entrainment_coefficient,
                energy_budget=self._energy_budget,
                max_dt=self.max_dt if not self._inflows else min(self.max_dt, 1.0),
                inflow_end=self._inflow_end,
                zmin=self._zmin,
                order=float(self.order),
                halo=float(self.order),
                stop_fraction=self.stop_energy_fraction,
                threads=float(numba.get_num_threads()),
                curvature=1.0 if self.curvature else 0.0,
                track=1.0 if self._tracking else 0.0,
                mech_budget=self._mech_budget,
                seal=1.0 if self.seal_deposits else 0.0,
            ),
            dtype=float,
        )
        try:
            while True:
                t, steps, status = drv.advance(
                    self._state,
                    self._stage1,
                    self._stage2,
                    self._geometry.as_tuple(self._layout.status),
                    self._faces,
                    self._work,
                    self._rows,
                    self._active,
                    self._peaks,
                    self._layout.ghosts,
                    inflow,
                    self._erodible,
                    settings,
                    self._kind,
                    self._params,
                    self._time,
                    float(target),  # an int target would compile a second `advance`
                    STEP_BUDGET if budget is None else int(budget),
                    self._acc,
                    self._where,
                    self._fluxes,
                    sentinels,
                )
                self._time = float(t)
                self._steps += int(steps)
                if bar is not None:
                    bar.n = self._time - start
                    bar.set_postfix(
                        steps=self._steps,
                        speed=f"{self._acc[drv.ACC_MAX_SPEED]:.2f} m/s",
                        moving=f"{self.moving_volume():.4g} m³",
                        refresh=False,
                    )
                    bar.refresh()
                if status in (drv.NON_FINITE, drv.ENERGY_GROWTH):
                    self._fail(status)
                if status != drv.BUDGET or budget is not None:
                    return status
        finally:
            if self.threads is not None:
                numba.set_num_threads(previous)

    def _fail(self, status: int) -> None:
        self._write_fields()
        j, i = (int(v) for v in self._where)
        r, c = j - PAD, i - PAD
        node = r * self._layout.ncols + c
        grid = self._grid
        x, y = float(grid.x_of_node[node]), float(grid.y_of_node[node])
        step = self._steps + 1
        mech = float(self._acc[drv.ACC_MECHANICAL])
        if status == drv.NON_FINITE:
            what = "non-finite thickness or momentum"
        elif mech > 0.0:
            what = (
                f"total mechanical energy {mech / self._mech_budget:.6g} times what the "
                "released material can have (kinetic plus potential; a stable run only "
                "loses energy)"
            )
        else:
            what = "kinetic energy above what the released material can supply"
        courant = self._acc[drv.ACC_COURANT]
        hint = (
            f"; the fixed time step {self.fixed_dt:g} s reached Courant number {courant:.3g}"
            f" (stable up to 1)"
            if self.fixed_dt
            else ""
        )
        raise InstabilityError(
            f"the depth-averaged run became unstable at t = {self._time:.6g} s, step {step}, "
            f"node {node} (x = {x:g}, y = {y:g}): {what}{hint}. The state and peak fields of "
            f"the last good step are kept on the grid.",
            time=self._time,
            step=step,
            node=node,
        )

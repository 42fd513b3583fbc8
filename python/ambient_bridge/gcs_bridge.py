"""Drake GcsTrajectoryOptimization for a point robot among axis-aligned free boxes.

Configured as the paper's maze appendix: Bezier regions of order 3, C1 path
continuity, zero velocity at start and goal, time + path-length cost, per-axis
velocity bounds, rounding over at most 10 paths, Clarabel.
"""
import logging
import math
import time

import numpy as np
import pydrake  # noqa: F401  (import first so that the drake logger exists)
from pydrake.geometry.optimization import GraphOfConvexSetsOptions, HPolyhedron, Point
from pydrake.planning import GcsTrajectoryOptimization
from pydrake.solvers import ClarabelSolver

logging.getLogger("drake").setLevel(logging.WARNING)


class GcsPlanner:
    """The free-space regions are added once; each query adds and removes its points."""

    def __init__(self, lows, highs, order, continuity, v_max, max_rounded_paths,
                 time_cost, path_length_cost):
        self.gcs = GcsTrajectoryOptimization(len(v_max))
        boxes = [HPolyhedron.MakeBox(np.array(lo), np.array(hi)) for lo, hi in zip(lows, highs)]
        self.regions = self.gcs.AddRegions(boxes, order=int(order))
        if continuity > 0:
            self.gcs.AddPathContinuityConstraints(int(continuity))
        self.gcs.AddTimeCost(float(time_cost))
        self.gcs.AddPathLengthCost(float(path_length_cost))
        v = np.array(v_max, dtype=float)
        self.gcs.AddVelocityBounds(-v, v)
        self.v_max = v
        opts = GraphOfConvexSetsOptions()
        opts.convex_relaxation = True
        opts.preprocessing = True
        opts.max_rounded_paths = int(max_rounded_paths)
        opts.solver = ClarabelSolver()
        self.options = opts

    def solve(self, start, goal, horizon, dense_spacing):
        """Returns (ok, message, waypoints [H][dim], duration, dense [M][dim], seconds).

        Waypoints are equally spaced in real time; `dense` samples the same trajectory
        at most `dense_spacing` metres apart for re-checking.
        """
        src = self.gcs.AddRegions([Point(np.array(start, dtype=float))], order=0)
        dst = self.gcs.AddRegions([Point(np.array(goal, dtype=float))], order=0)
        try:
            # Path continuity does not reach edges into order-0 subgraphs: pin the
            # velocity at both ends to zero explicitly.
            self.gcs.AddEdges(src, self.regions).AddZeroDerivativeConstraints(1)
            self.gcs.AddEdges(self.regions, dst).AddZeroDerivativeConstraints(1)
            t0 = time.perf_counter()
            traj, result = self.gcs.SolvePath(src, dst, self.options)
            elapsed = time.perf_counter() - t0
            if not result.is_success():
                return False, f"GCS failed: {result.get_solution_result()}", [], 0.0, [], elapsed
            ts, te = traj.start_time(), traj.end_time()
            duration = te - ts
            times = np.linspace(ts, te, int(horizon))
            waypoints = [traj.value(t).ravel().tolist() for t in times]
            # Speed is at most |v_max| (per-axis bounds), so this spacing in time keeps
            # consecutive dense samples within dense_spacing metres.
            n = max(2, int(math.ceil(duration * float(np.linalg.norm(self.v_max)) / dense_spacing)) + 1)
            dense = [traj.value(t).ravel().tolist() for t in np.linspace(ts, te, n)]
            return True, "ok", waypoints, duration, dense, elapsed
        finally:
            self.gcs.RemoveSubgraph(src)
            self.gcs.RemoveSubgraph(dst)

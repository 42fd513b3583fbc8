"""OMPL RRT / RRTConnect over a box-bounded real vector space.

The state-validity callable is supplied by Rust (a pyo3 object), so OMPL checks states
with ambient's own collision code.
"""
import time

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

PLANNERS = {"rrt": og.RRT, "rrt_connect": og.RRTConnect}


class _RustMotionValidator(ob.MotionValidator):
    """Delegates OMPL's motion checks to an exact Rust segment check."""

    def __init__(self, si, check):
        super().__init__(si)
        self._check = check

    def checkMotion(self, s1, s2, *last_valid):
        if last_valid:
            raise NotImplementedError("checkMotion with lastValid is not bridged")
        return self._check(s1, s2)


class OmplProblem:
    """One space and validity checker, reused across queries.

    `check_motion`, when given, replaces OMPL's discrete motion validator; otherwise
    motions are checked every `resolution` metres (or radians).
    """

    def __init__(self, lower, upper, is_valid, check_motion, resolution, planner, range_,
                 goal_bias):
        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        if planner not in PLANNERS:
            raise ValueError(f"unknown OMPL planner {planner!r}; known: {sorted(PLANNERS)}")
        self.dim = len(lower)
        self.space = ob.RealVectorStateSpace(self.dim)
        bounds = ob.RealVectorBounds(self.dim)
        for i, (lo, hi) in enumerate(zip(lower, upper)):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.ss = og.SimpleSetup(self.space)
        self.ss.setStateValidityChecker(is_valid)
        self.si = self.ss.getSpaceInformation()
        # OMPL's resolution is a fraction of the space's maximum extent; ours is in
        # metres (or radians).
        self.si.setStateValidityCheckingResolution(resolution / self.space.getMaximumExtent())
        if check_motion is not None:
            self.motion_validator = _RustMotionValidator(self.si, check_motion)
            self.si.setMotionValidator(self.motion_validator)
        self.planner = planner
        self.range = float(range_)
        self.goal_bias = float(goal_bias)

    def _state(self, values):
        s = self.space.allocState()
        for i, v in enumerate(values):
            s[i] = float(v)
        return s

    def solve(self, start, goal, seed, time_limit):
        """Returns (solved, status, path, seconds); the path is the raw planner output."""
        # Reseeding OMPL's seed generator before the planner (and its sampler) exist
        # makes each query reproducible on its own.
        ou.RNG.setSeed(int(seed))
        self.ss.clear()
        planner = PLANNERS[self.planner](self.si)
        if self.range > 0:
            planner.setRange(self.range)
        if self.planner == "rrt":
            planner.setGoalBias(self.goal_bias)
        self.ss.setPlanner(planner)
        self.ss.setStartAndGoalStates(self._state(start), self._state(goal))
        t0 = time.perf_counter()
        status = self.ss.solve(float(time_limit))
        elapsed = time.perf_counter() - t0
        if not self.ss.haveExactSolutionPath():
            return False, str(status), [], elapsed
        path = self.ss.getSolutionPath()
        states = [
            [path.getState(k)[i] for i in range(self.dim)] for k in range(path.getStateCount())
        ]
        return True, str(status), states, elapsed

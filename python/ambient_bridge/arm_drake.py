"""Drake on the arm scene: a MultibodyPlant of the spherized Panda welded at its base,
the scene's primitives on the world body, the SRDF's disabled pairs filtered out.

Used as the reference for our kinematics and signed distances, and as the reference
IK (InverseKinematics + MinimumDistanceLowerBoundConstraint, SNOPT).
"""
import logging
import re
import time

import numpy as np
import pydrake  # noqa: F401  (import first so that the drake logger exists)
from pydrake.geometry import (Box, Capsule, CollisionFilterDeclaration, Cylinder,
                              GeometrySet, ProximityProperties, Sphere)
from pydrake.math import RigidTransform
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.planning import RobotDiagramBuilder
from pydrake.solvers import SnoptSolver, IpoptSolver, SolverOptions

# Parsing warns about URDF tags Drake ignores (safety_controller, mimic): not ours.
logging.getLogger("drake").setLevel(logging.ERROR)


def _transform(position, quat_xyzw):
    x, y, z, w = quat_xyzw
    return RigidTransform(Quaternion(w, x, y, z), np.asarray(position, dtype=float))


def _shape(spec):
    kind = spec["kind"]
    if kind == "box":
        h = spec["half_extents"]
        return Box(2 * h[0], 2 * h[1], 2 * h[2])
    if kind == "cylinder":
        return Cylinder(spec["radius"], spec["length"])
    if kind == "capsule":
        return Capsule(spec["radius"], spec["length"])
    if kind == "sphere":
        return Sphere(spec["radius"])
    raise ValueError(f"unknown shape kind {kind!r}")


def _solver(name, time_limit):
    """SNOPT or IPOPT with a time limit (s) and IPOPT's printing off."""
    options = SolverOptions()
    if name == "snopt":
        solver = SnoptSolver()
        options.SetOption(solver.solver_id(), "Time limit", float(time_limit))
    else:
        solver = IpoptSolver()
        options.SetOption(solver.solver_id(), "max_cpu_time", float(time_limit))
        options.SetOption(solver.solver_id(), "print_level", 0)
    return solver, options


class DrakeArm:
    """urdf: the robot's URDF text (visuals are dropped: Drake needs no meshes here);
    disabled: [(link1, link2)] from the SRDF; base: (position, quat_xyzw);
    obstacles: [(name, shape dict, position, quat_xyzw)]."""

    def __init__(self, urdf, disabled, base, obstacles, end_effector):
        urdf = re.sub(r"<visual>.*?</visual>", "", urdf, flags=re.S)
        builder = RobotDiagramBuilder(time_step=0.0)
        plant = builder.plant()
        parser = Parser(plant)
        (model,) = parser.AddModelsFromString(urdf, "urdf")
        root = plant.GetFrameByName("panda_link0", model)
        plant.WeldFrames(plant.world_frame(), root, _transform(*base))
        props = ProximityProperties()
        for k, (name, shape, position, quat) in enumerate(obstacles):
            plant.RegisterCollisionGeometry(plant.world_body(), _transform(position, quat),
                                            _shape(shape), f"obstacle_{k}_{name}", props)
        plant.Finalize()
        self.builder_scene_graph = builder.scene_graph()
        self.diagram = builder.Build()
        self.plant = plant
        self.model = model
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        sg = self.diagram.scene_graph()
        sg_context = sg.GetMyMutableContextFromRoot(self.context)
        manager = sg.collision_filter_manager(sg_context)
        for a, b in disabled:
            ga = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(a, model))
            gb = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(b, model))
            if ga and gb:
                manager.Apply(CollisionFilterDeclaration().ExcludeBetween(
                    GeometrySet(ga), GeometrySet(gb)))
        self.ee_frame = plant.GetFrameByName(end_effector, model)
        self.lower = plant.GetPositionLowerLimits()
        self.upper = plant.GetPositionUpperLimits()

    def link_poses(self, q, names):
        """World poses of the named bodies at q, as 4x4 row-major lists."""
        self.plant.SetPositions(self.plant_context, np.asarray(q, dtype=float))
        out = []
        for n in names:
            X = self.plant.EvalBodyPoseInWorld(self.plant_context, self.plant.GetBodyByName(n, self.model))
            out.append(X.GetAsMatrix4().tolist())
        return out

    def signed_distance(self, q, max_distance):
        """The minimum signed distance over unfiltered geometry pairs (within
        max_distance; +inf if none is that close), and the number of pairs reported."""
        self.plant.SetPositions(self.plant_context, np.asarray(q, dtype=float))
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance)
        if not pairs:
            return float("inf"), 0
        return float(min(p.distance for p in pairs)), len(pairs)

    def solve_ik(self, target, clearance, seed, restarts, tolerance, solver_name, time_limit):
        """Position IK with MinimumDistanceLowerBoundConstraint(clearance): random
        restarts within the joint limits; returns (q or None, restarts used, seconds)."""
        rng = np.random.default_rng(seed)
        target = np.asarray(target, dtype=float)
        t0 = time.perf_counter()
        for r in range(restarts):
            ik = InverseKinematics(self.plant, self.plant_context)
            ik.AddPositionConstraint(self.ee_frame, np.zeros(3), self.plant.world_frame(),
                                     target - tolerance, target + tolerance)
            ik.AddMinimumDistanceLowerBoundConstraint(clearance, 0.01)
            guess = rng.uniform(self.lower, self.upper)
            prog = ik.get_mutable_prog()
            solver, options = _solver(solver_name, time_limit)
            result = solver.Solve(prog, guess, options)
            if result.is_success():
                return result.GetSolution(ik.q()).tolist(), r + 1, time.perf_counter() - t0
        return None, restarts, time.perf_counter() - t0

    def solve_kto(self, initial, order, margin, samples, energy, solver_name, time_limit,
                  influence):
        """The paper's D_p problem with Drake's KinematicTrajectoryOptimization: a clamped
        uniform B-spline of `order` with len(initial) control points on s in [0, 1]
        (duration fixed to 1), the end points fixed to the first and last of `initial`,
        the URDF's position bounds, MinimumDistanceLowerBoundConstraint(margin) at
        `samples` evenly spaced s, and the exact energy sum_d c_d^T E c_d (E = `energy`,
        n x n, the same matrix as the native optimiser's). `initial` (control points)
        is the initial guess. Returns (success, status, control points, CPU seconds)."""
        from pydrake.math import BsplineBasis, KnotVectorType
        from pydrake.planning import KinematicTrajectoryOptimization
        from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
        from pydrake.trajectories import BsplineTrajectory

        n = len(initial)
        dof = self.plant.num_positions()
        t0 = time.process_time()
        kto = KinematicTrajectoryOptimization(dof, n, order, 1.0)
        prog = kto.get_mutable_prog()
        kto.AddDurationConstraint(1.0, 1.0)
        q0 = np.asarray(initial[0], dtype=float)
        q1 = np.asarray(initial[-1], dtype=float)
        kto.AddPathPositionConstraint(q0, q0, 0.0)
        kto.AddPathPositionConstraint(q1, q1, 1.0)
        kto.AddPositionBounds(self.lower, self.upper)
        cps = kto.control_points()  # dof x n
        x = np.concatenate([cps[:, i] for i in range(n)])
        E = np.asarray(energy, dtype=float)
        H = 2.0 * np.kron(E, np.eye(dof))
        prog.AddQuadraticCost(H, np.zeros(dof * n), x, is_convex=True)
        constraint = MinimumDistanceLowerBoundConstraint(
            self.plant, float(margin), self.plant_context, None, float(influence))
        for s in np.linspace(0.0, 1.0, int(samples)):
            kto.AddPathPositionConstraint(constraint, float(s))
        basis = BsplineBasis(order, n, KnotVectorType.kClampedUniform, 0.0, 1.0)
        guess = BsplineTrajectory(basis, [np.asarray(c, dtype=float).reshape(dof, 1)
                                          for c in initial])
        kto.SetInitialGuess(guess)
        solver, options = _solver(solver_name, time_limit)
        result = solver.Solve(prog, None, options)
        traj = kto.ReconstructTrajectory(result)
        out = [np.asarray(c).reshape(-1).tolist() for c in traj.control_points()]
        status = str(result.get_solution_result())
        return bool(result.is_success()), status, out, time.process_time() - t0

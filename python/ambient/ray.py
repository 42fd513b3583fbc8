"""Scale-out on Ray: paired dataset generation shard by shard, sweeps run by run.

Generation: the driver opens (or resumes) each dataset folder, hands every shard not
yet finished to a Ray task, and lists the finished shards in the manifest in order.
Each task builds the same ``ambient.GenerationJob`` and generates its shard with the
Rust generator: a shard depends only on the seed, the config and its index, so the
shards are byte-identical to a single-machine ``ambient generate`` whatever the number
of workers. A task writes its shard file, then ``<shard>.entry.json`` beside it (both
atomically); a killed driver, run again, keeps every shard whose entry and checksum
are on disk. The entries are removed once the manifest lists every shard.

Sweeps: the driver generates the sweep's datasets (as above, unless ``--data`` names
them), runs each train-and-evaluate run as a Ray task with the CPUs and GPUs it asks
for, then writes the sweep's reports over every run (``ambient.Sweep``).

Command line::

    python -m ambient.ray generate shelf --out data/shelf --dp 100000 --dq 1000000 \\
        --ray auto                    # an existing cluster (`ray start --head` …)
    python -m ambient.ray generate maze --out data/maze --ray local --num-cpus 2
    python -m ambient.ray sweep --config configs/shelf_sweep.toml --ray auto \\
        --cpus-per-run 4 --gpus-per-run 1

``--ray local`` starts a private Ray instance on this machine (loopback only, no
dashboard, no usage reporting); any other value is passed to ``ray.init(address=…)``
(``auto``, ``ray://head:10001``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

import ambient

ENTRY_SUFFIX = ".entry.json"


def connect(address: str = "local", num_cpus: int | None = None):
    """Starts (``local``) or joins (any other address) Ray; returns the ray module."""
    import ray

    if ray.is_initialized():
        return ray
    if address == "local":
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        ray.init(
            num_cpus=num_cpus,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            log_to_driver=False,
            configure_logging=False,
        )
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    return ray


# ----------------------------------------------------------------------------
# Generation

_JOBS: dict[str, ambient.GenerationJob] = {}


def _job(args: dict) -> ambient.GenerationJob:
    """The job of `args`, built once per worker process (its Drake or OMPL worker
    processes then serve every shard that process generates)."""
    key = json.dumps(args, sort_keys=True)
    if key not in _JOBS:
        _JOBS[key] = ambient.GenerationJob(
            args["environment"],
            config=args["config"],
            scene=args["scene"],
            workers=args.get("workers", 1),
        )
    return _JOBS[key]


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def generate_shard(args: dict, out: str, dataset: str, k: int) -> dict:
    """Generates shard `k` of `dataset` (a Ray task's body): the shard file, then its
    manifest entry beside it."""
    entry = _job(args).shard(out, dataset, k)
    folder = Path(out) / dataset
    _atomic_write(folder / (entry["file"] + ENTRY_SUFFIX), json.dumps(entry))
    return entry


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return "sha256:" + h.hexdigest()


def _finished_entries(folder: Path) -> dict[str, dict]:
    """Entries a previous driver's tasks left, by shard file, whose shard is intact."""
    found = {}
    for p in sorted(folder.glob("*" + ENTRY_SUFFIX)):
        try:
            entry = json.loads(p.read_text())
            shard = folder / entry["file"]
            if shard.exists() and _sha256(shard) == entry["sha256"]:
                found[entry["file"]] = entry
        except (OSError, ValueError, KeyError):
            pass  # a damaged entry: the shard is generated again
    return found


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def generate(
    environment: str,
    out: str | os.PathLike,
    config: dict | None = None,
    scene: str | os.PathLike | None = None,
    datasets: tuple[str, ...] = ("dp", "dq"),
    cpus_per_task: float = 1,
    workers_per_task: int = 1,
    progress: bool = True,
) -> dict[str, dict]:
    """Generates (or resumes) `out/dp` and `out/dq` on the connected Ray cluster
    (`connect` first); returns their manifests. Arguments as `ambient.GenerationJob`:
    `config` is the full config as a dict (the TOML of `ambient generate --config`)."""
    import ray

    out = str(Path(out).resolve())
    args = {
        "environment": environment,
        "config": config or {},
        "scene": str(Path(scene).resolve()) if scene else None,
        "workers": workers_per_task,
    }
    job = _job(args)
    # Every task gets the resolved config, so a worker's defaults cannot differ.
    args["config"] = job.config
    task = ray.remote(num_cpus=cpus_per_task)(generate_shard)
    manifests = {}
    for dataset in datasets:
        started = time.time()
        manifest = job.open(out, dataset)
        folder = Path(out) / dataset
        total, listed = manifest["total_shards"], len(manifest["shards"])
        names = [ambient.GenerationJob.shard_file(k) for k in range(total)]
        done = _finished_entries(folder)
        results = {k: done[names[k]] for k in range(listed, total) if names[k] in done}
        pending = {task.remote(args, out, dataset, k): k for k in range(listed, total) if k not in results}
        if progress:
            _log(f"{dataset}: {total} shards, {listed} listed, {len(results)} finished before, {len(pending)} to generate")
        next_k = listed
        while True:
            batch = []
            while next_k in results:
                batch.append(results.pop(next_k))
                next_k += 1
            if batch or next_k == total:
                manifest = job.record(out, dataset, batch)
            if not pending:
                break
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                results[k] = ray.get(ref)
                if progress:
                    _log(f"{dataset}: shard {k + 1}/{total} ({results[k]['count']} samples)")
        for p in folder.glob("*" + ENTRY_SUFFIX):
            p.unlink()
        if progress:
            c = manifest["counts"]
            _log(f"{folder}: {c['succeeded']}/{c['requested']} samples ({c['failed_attempts']} failed attempts) in {time.time() - started:.1f} s")
        manifests[dataset] = manifest
    return manifests


def _config_from_args(a) -> dict:
    """The generation config: the TOML file, then the flags, as `ambient generate`."""
    config: dict = {}
    if a.config:
        import tomllib

        config = tomllib.loads(Path(a.config).read_text())

    def put(path: str, value):
        if value is None:
            return
        node = config
        *parents, leaf = path.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value

    put("dp.count", a.dp)
    put("dq.count", a.dq)
    put("common.seed", a.seed)
    put("common.horizon", a.horizon)
    put("common.shard_size", a.shard_size)
    if a.environment == "maze":
        put("dq.planner", a.dq_planner)
        put("dq.range", a.rrt_range)
    else:
        put("dq.plan.planner", a.dq_planner)
        put("dp.solver", a.dp_solver)
    return config


# ----------------------------------------------------------------------------
# Sweeps


def sweep_run(sweep_args: dict, names: list[str], device: str) -> dict:
    """Trains and evaluates the runs `names` of a sweep (a Ray task's body), without
    writing the sweep's reports."""
    s = ambient.Sweep(**sweep_args)
    return s.run(names, device=device, reports=False)


def sweep(
    config: str | os.PathLike,
    out=None,
    data=None,
    steps=None,
    queries=None,
    device: str = "cpu",
    cpus_per_run: float = 1,
    gpus_per_run: float = 0,
    cpus_per_generation_task: float = 1,
    progress: bool = True,
) -> dict:
    """Runs a sweep on the connected Ray cluster: its datasets (unless `data`), then
    every run as a task, then the reports over all runs; returns the results."""
    import ray

    sweep_args = {
        "config": str(Path(config).resolve()),
        "out": str(Path(out).resolve()) if out else None,
        "data": str(Path(data).resolve()) if data else None,
        "steps": steps,
        "queries": queries,
    }
    s = ambient.Sweep(**sweep_args)
    # Absolute paths for the tasks: a worker's working directory need not be ours.
    sweep_args["out"] = str(Path(s.out).resolve())
    s = ambient.Sweep(**sweep_args)
    gen = s.data_generation()
    if gen is not None:
        generate(gen["environment"], s.data_dir, gen["config"], gen["scene"],
                 cpus_per_task=cpus_per_generation_task, progress=progress)
    sweep_args["data"] = str(Path(s.data_dir).resolve())
    names = s.run_names()
    task = ray.remote(num_cpus=cpus_per_run, num_gpus=gpus_per_run)(sweep_run)
    pending = {task.remote(sweep_args, [n], device): n for n in names}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            name = pending.pop(ref)
            ray.get(ref)
            if progress:
                _log(f"sweep: run {name} done ({len(names) - len(pending)}/{len(names)})")
    # Every run is finished: this trains nothing, re-reads each evaluation and writes
    # the reports over all of them.
    return ambient.Sweep(**sweep_args).run(None, device=device, reports=True)


# ----------------------------------------------------------------------------


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ambient.ray", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    def ray_flags(q):
        q.add_argument("--ray", default="local", help="`local` (a private instance here) or a cluster address for ray.init")
        q.add_argument("--num-cpus", type=int, help="CPUs of a `local` instance (default: all)")

    g = sub.add_parser("generate", help="paired datasets, shard by shard (as `ambient generate`)")
    g.add_argument("environment", choices=["maze", "shelf"])
    g.add_argument("--out", required=True, help="output folder; OUT/dp and OUT/dq are created (or resumed)")
    g.add_argument("--scene", help="scene file (default: the built-in maze or shelf)")
    g.add_argument("--config", help="TOML file with a full datasets config; flags override it")
    g.add_argument("--dp", type=int, help="D_p samples")
    g.add_argument("--dq", type=int, help="D_q samples")
    g.add_argument("--seed", type=int)
    g.add_argument("--horizon", type=int, help="waypoints per plan")
    g.add_argument("--shard-size", type=int, help="query slots per shard (= per task)")
    g.add_argument("--dq-planner", help="maze: ompl-rrt, native-rrt, …; shelf: native-rrt-connect or ompl-rrt-connect")
    g.add_argument("--dp-solver", help="shelf: native or drake")
    g.add_argument("--rrt-range", type=float, help="maze: RRT range (m)")
    g.add_argument("--cpus-per-task", type=float, default=1)
    ray_flags(g)

    s = sub.add_parser("sweep", help="a sweep, run by run (as `ambient sweep`)")
    s.add_argument("--config", required=True, help="TOML sweep file")
    s.add_argument("--out")
    s.add_argument("--data", help="existing datasets (a folder holding dp/ and dq/)")
    s.add_argument("--steps", type=int)
    s.add_argument("--queries", type=int)
    s.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (each task's)")
    s.add_argument("--cpus-per-run", type=float, default=1)
    s.add_argument("--gpus-per-run", type=float, default=0)
    ray_flags(s)

    a = p.parse_args(argv)
    try:
        if a.command == "generate":
            config = _config_from_args(a)
            connect(a.ray, a.num_cpus)
            generate(a.environment, a.out, config, a.scene, cpus_per_task=a.cpus_per_task)
        else:
            connect(a.ray, a.num_cpus)
            r = sweep(a.config, a.out, a.data, a.steps, a.queries, a.device, a.cpus_per_run, a.gpus_per_run)
            _log(f"sweep: {len(r['runs'])} runs; reports in {r['config']['out']}")
    except (ambient.AmbientError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    # Run the imported module's main, so that Ray pickles its task functions by
    # reference (ambient.ray) rather than by value from __main__.
    from ambient.ray import main as _main

    sys.exit(_main())

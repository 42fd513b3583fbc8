//! A bridge worker process: serves OMPL/GCS queries on stdin/stdout for a
//! `WorkerPool`. The `ambient` CLI offers the same as `ambient bridge-worker`.
fn main() {
    std::process::exit(ambient_planners::bridge::worker::serve_stdio());
}

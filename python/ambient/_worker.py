"""An OMPL/Drake bridge worker process: serves the generator's requests on
stdin/stdout (the Python-side twin of ``ambient bridge-worker``)."""

import sys

from ambient._ambient import serve_bridge_worker

if __name__ == "__main__":
    sys.exit(serve_bridge_worker())

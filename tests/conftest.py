import os

os.environ.setdefault("MUJOCO_GL", "egl")

if os.environ.get("PYTEST_XDIST_WORKER"):
    # `make test` runs the suite on one pytest-xdist worker per core: one torch thread each (and in the
    # example scripts' subprocesses), or the workers' thread pools oversubscribe the cores (torch
    # defaults to one thread per physical core).
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)

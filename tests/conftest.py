import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

if os.environ.get("PYTEST_XDIST_WORKER"):
    # `make test` runs the suite on one pytest-xdist worker per core: one torch thread each (and in the
    # example scripts' subprocesses), or the workers' thread pools oversubscribe the cores (torch
    # defaults to one thread per physical core).
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)


@pytest.fixture
def one_torch_thread():
    """One torch thread for the test, as every CI worker runs; the thread count is restored after."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)

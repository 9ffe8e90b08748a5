"""``mompo_sb3.policies.relu``: F.relu's values and gradients, eager and inside torch.compile (where its backward
reads the saved output's sign in place of a bool mask, which Inductor's CPU kernels handle slowly)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch as th
from torch import nn
from torch.nn import functional as F

from mompo_sb3.policies import ReLU, ResidualBlock, _ReLUFromOutput, relu

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "investigations"))
from torch_relu import use_torch_relu  # noqa: E402  (the update benchmark's baseline: torch's ReLU modules back in)


def inputs_with_zeros(seed: int = 0) -> th.Tensor:
    x = th.randn(64, 48, generator=th.Generator().manual_seed(seed))
    x[::7, ::5] = 0.0  # exact zeros: relu's derivative there is 0 (torch's convention), and so is sign(0)
    return x


def value_and_grad(fn, x: th.Tensor, upstream: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    x = x.clone().requires_grad_(True)
    out = fn(x)
    (grad,) = th.autograd.grad(out, x, upstream)
    return out.detach(), grad


def test_relu_from_output_equals_f_relu_exactly():
    x = inputs_with_zeros()
    upstream = th.randn_like(x)
    expected = value_and_grad(F.relu, x, upstream)
    got = value_and_grad(_ReLUFromOutput.apply, x, upstream)
    assert th.equal(got[0], expected[0]) and th.equal(got[1], expected[1])
    assert (got[1][x == 0] == 0).all() and (got[1][x < 0] == 0).all()
    assert th.equal(got[1][x > 0], upstream[x > 0])


def test_relu_outside_compile_is_f_relu():
    x = inputs_with_zeros(1)
    upstream = th.randn_like(x)
    for fn in (relu, ReLU()):
        got = value_and_grad(fn, x, upstream)
        expected = value_and_grad(F.relu, x, upstream)
        assert th.equal(got[0], expected[0]) and th.equal(got[1], expected[1])
    assert isinstance(ReLU(), nn.ReLU)


@pytest.mark.parametrize("weights_need_grad", [True, False])
def test_compiled_block_matches_eager_with_and_without_weight_gradients(weights_need_grad):
    """The case the custom backward is for: a residual block whose weights are frozen (the policy's pathwise loss
    through the critic: only the input's gradient), and the ordinary one; compiled against eager F.relu."""
    th.manual_seed(0)
    block = ResidualBlock(16, expansion=4)
    for parameter in block.parameters():
        parameter.requires_grad_(weights_need_grad)
    reference = ResidualBlock(16, expansion=4)
    reference.load_state_dict(block.state_dict())
    reference.act = nn.ReLU()  # torch's own
    for parameter in reference.parameters():
        parameter.requires_grad_(weights_need_grad)
    x = th.randn(32, 16)
    upstream = th.randn(32, 16)

    def run(module, fn):
        inputs = x.clone().requires_grad_(True)
        out = fn(inputs)
        out.backward(upstream)
        grads = [p.grad.clone() for p in module.parameters()] if weights_need_grad else []
        return out.detach(), inputs.grad, grads

    compiled = th.compile(block, fullgraph=True)
    got, expected = run(block, compiled), run(reference, reference)
    th.testing.assert_close(got[0], expected[0])
    th.testing.assert_close(got[1], expected[1])
    for g, e in zip(got[2], expected[2], strict=True):
        th.testing.assert_close(g, e)


def compiled_graph_ops(module: nn.Module, x: th.Tensor) -> set[str]:
    """The aten ops of the forward and backward graphs torch.compile (AOT autograd, Inductor's partitioner) makes."""
    from functorch.compile import make_boxed_func
    from torch._dynamo.backends.common import aot_autograd
    from torch._functorch.partitioners import min_cut_rematerialization_partition

    ops: set[str] = set()

    def record(graph_module, example_inputs):
        ops.update(str(node.target) for node in graph_module.graph.nodes if node.op == "call_function")
        return make_boxed_func(graph_module.forward)

    backend = aot_autograd(fw_compiler=record, bw_compiler=record, partition_fn=min_cut_rematerialization_partition)
    th._dynamo.reset()
    th.compile(module, backend=backend, fullgraph=True)(x.clone().requires_grad_(True)).sum().backward()
    return ops


def test_inside_compile_the_backward_reads_the_outputs_sign_not_a_mask():
    """The switch works under torch.compile: the graphs hold ``sign``, not ``threshold_backward`` (whose ``x <= 0``
    mask the partitioner may save as a bool tensor); torch's ReLU, for contrast, gives ``threshold_backward``."""
    block = ResidualBlock(16)
    for parameter in block.parameters():
        parameter.requires_grad_(False)
    x = th.randn(32, 16)
    ours = compiled_graph_ops(block, x)
    assert "aten.sign.default" in ours and "aten.threshold_backward.default" not in ours
    block.act = nn.ReLU()
    assert "aten.threshold_backward.default" in compiled_graph_ops(block, x)


def test_compiled_training_is_the_same_with_torch_relu():
    """What the change promises for training: the compiled update of the ``humanoid-teachers`` preset (SimBa
    block, ReLU actor, the pathwise loss through frozen critic weights) with this ReLU and with torch's ``nn.ReLU``
    swapped back in gives the same parameters after the same updates."""
    from mompo_sb3 import MOMPO

    def trained(torch_relu: bool) -> dict[str, th.Tensor]:
        th._dynamo.reset()
        model = MOMPO.preset(
            "humanoid-teachers", "MlpPolicy", "Pendulum-v1", seed=0,
            learning_starts=64, batch_size=32, buffer_size=1000,
            policy_kwargs={"net_arch": {"pi": [32, 32], "qf": [32]},
                           "critic_encoder": {"width": 16, "blocks": 1, "expansion": 4, "action_input": "encoder"}},
        )  # fmt: skip
        assert model.compile == "update"
        if torch_relu:
            assert use_torch_relu(model.policy) > 0
        model.learn(96)
        assert model._n_updates >= 30
        return {name: value.detach().clone() for name, value in model.policy.state_dict().items()}

    ours, torchs = trained(False), trained(True)
    assert ours.keys() == torchs.keys()
    different = [name for name in ours if not th.equal(ours[name], torchs[name])]
    assert not different, different

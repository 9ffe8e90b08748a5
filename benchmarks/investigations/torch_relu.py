"""The baseline of the ReLU without a bool mask (``mompo_sb3.policies.ReLU``): torch's own ReLU modules in its place.

``python benchmarks/update_speed.py --variants NAME NAME-torch-relu`` times a variant against it (docs/log/).
"""

from __future__ import annotations

from torch import nn

from mompo_sb3.policies import ReLU


def use_torch_relu(module: nn.Module) -> int:
    """Replace every :class:`ReLU` inside ``module`` by ``torch.nn.ReLU`` (the same values and gradients; under
    torch.compile the partitioner may then save bool masks): the baseline of ``benchmarks/update_speed.py``'s
    ``-torch-relu`` variants and of the tests. Returns how many were replaced."""
    replaced = 0
    for parent in list(module.modules()):
        for name, child in list(parent.named_children()):
            if isinstance(child, ReLU):
                setattr(parent, name, nn.ReLU())
                replaced += 1
    return replaced

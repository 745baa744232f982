"""The paper's CNN (Sec. III-C) as a PyTorch module: :class:`TraversabilityNet`.

Architecture (paper): a 60 x 60 px input; 3x3 convolution, 5 maps; 3x3 convolution,
5 maps; 2x2 max pooling; 3x3 convolution, 5 maps; fully connected, 128; fully
connected, 2, softmax. ReLU after every layer but the last. Convolutions are
"valid" (no padding): 60 -> 58 -> 56 -> 28 -> 26, so the dense layer sees
26 x 26 x 5 = 3380 features.

Input: a batch ``(N, 1, 60, 60)`` of float32 patches in the frame of
:mod:`travlib.patches` (heights [m] relative to the robot, the robot facing the
right of the patch), with no further scaling. Output: logits ``(N, 2)``; class 1
is the positive one (traversable, or turnable for a turnability model).

``offset_invariant``
    With ``True``, the first convolution's kernels are constrained to sum to zero
    (the stored weights are centred in :meth:`TraversabilityNet.conv1_weight`), so the
    network's output does not change when a constant is added to the whole patch.
    The paper's centring of the patch on the robot's height then changes nothing,
    and a dense map can run the convolutions once over a whole map instead of once
    per patch (:mod:`travlib.mapping`). With ``False`` it is exactly the paper's
    network.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

#: Side of the network's input [px] (the paper's 60 x 60 patch).
INPUT_PX = 60

#: Feature maps of each convolution and units of the hidden dense layer (the paper's).
CONV_MAPS = 5
HIDDEN_UNITS = 128

#: Side of the last convolution's output [px]: 60 -> 58 -> 56 -> 28 -> 26.
FEATURE_PX = 26


class TraversabilityNet(nn.Module):
    """The paper's CNN; see the module docstring.

    Parameters
    ----------
    offset_invariant : bool
        Constrain the first convolution's kernels to zero sum (invariance to a height offset).

    Attributes
    ----------
    conv1, conv2, conv3 : torch.nn.Conv2d
        3x3 valid convolutions with 1 -> 5, 5 -> 5 and 5 -> 5 channels.
    fc1 : torch.nn.Linear
        3380 -> 128 (the features flattened in ``(channel, row, column)`` order).
    fc2 : torch.nn.Linear
        128 -> 2.
    """

    def __init__(self, offset_invariant: bool = True) -> None:
        super().__init__()
        self.offset_invariant = bool(offset_invariant)
        self.conv1 = nn.Conv2d(1, CONV_MAPS, 3)
        self.conv2 = nn.Conv2d(CONV_MAPS, CONV_MAPS, 3)
        self.conv3 = nn.Conv2d(CONV_MAPS, CONV_MAPS, 3)
        self.fc1 = nn.Linear(CONV_MAPS * FEATURE_PX * FEATURE_PX, HIDDEN_UNITS)
        self.fc2 = nn.Linear(HIDDEN_UNITS, 2)

    def conv1_weight(self) -> torch.Tensor:
        """The first convolution's effective kernels ``(5, 1, 3, 3)`` (centred if offset invariant)."""
        w = self.conv1.weight
        if self.offset_invariant:
            w = w - w.mean(dim=(1, 2, 3), keepdim=True)
        return w

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """The last convolution's output ``(N, 5, 26, 26)`` after ReLU."""
        x = F.relu(F.conv2d(x, self.conv1_weight(), self.conv1.bias))
        x = F.relu(self.conv2(x))
        x = F.max_pool2d(x, 2)
        return F.relu(self.conv3(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(N, 2)`` of a batch ``(N, 1, 60, 60)``."""
        x = self.features(x).flatten(1)
        return self.fc2(F.relu(self.fc1(x)))

"""GQ-CNN architectures in PyTorch: the paper's ``gqcnn-3.0``, the CPU-efficient default
``gqcnn-cpu`` and its fully convolutional form.

A GQ-CNN maps a depth thumbnail (32 x 32, metres, grasp pixel at the centre, the approach's
image projection pointing down the middle column) and the pose input (gripper depth in metres,
approach angle to the optical axis in radians) to the probability that the suction grasp
succeeds. Both inputs are normalised inside the network with statistics stored in its buffers
(and in the model card), so callers pass raw metres and radians.

Architectures are described by :class:`ArchitectureSpec` and looked up by name in
:data:`ARCHITECTURES`; a checkpoint's model card names the architecture and carries its spec,
and a card whose spec differs from the code's is refused (see :mod:`suctionkit.learn.checkpoint`).
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from suctionkit.errors import ConfigError, did_you_mean

log = logging.getLogger(__name__)

DEPTH_MODES = ("pose_stream", "subtract", "offset_free")

POSE_INPUTS = ("gripper_depth_m", "approach_angle_rad")
"""The authors' suction pose input: gripper depth (m) and approach angle (rad), ``hand_poses``
columns 2 and 4. Always the first two inputs of the pose stream."""
EXTRA_POSE_INPUTS = ("centroid_distance_m", "visible_radius_m", "footprint_rms_m")
"""Pose inputs an architecture may add after :data:`POSE_INPUTS` (beyond the paper), each the
dataset field of that name: ``centroid_distance_m``, the distance from the grasp point to the
centroid of the object's visible points (both from the same depth image, camera frame), and
``visible_radius_m``, the RMS distance of those points to their centroid. The first says where
the mass is; the second how large the object looks, the image's cue to how heavy it is (the
label's target wrench is the object's own weight, :data:`suctionkit.constants.DEFAULT_TARGET_MASS`,
which no image shows). ``footprint_rms_m`` is the cup footprint's planarity in the same image
at full resolution, the RMS distance of the object's points under the cup's disc from the
approach plane, capped at 5 mm, which an unsupported footprint takes too
(:func:`suctionkit.planarity.compute_footprint_input`): surface detail of a few millimetres,
which decides the lip's seal, is finer than a 32 px thumbnail's pixels."""
NUM_POSE_INPUTS = len(POSE_INPUTS)


@dataclass(frozen=True)
class ConvSpec:
    """One convolution block: conv, then normalisation and ReLU, then optional max-pool.

    Attributes
    ----------
    filters : int
    kernel : int
        Square kernel side.
    pool : int
        Max-pool size and stride after the block (1: no pool).
    norm : {"none", "lrn", "bn"}
        Local response normalisation after the ReLU (the paper's), batch norm before the ReLU
        (folded into the convolution for inference), or nothing.
    """

    filters: int
    kernel: int
    pool: int = 1
    norm: str = "none"


@dataclass(frozen=True)
class ArchitectureSpec:
    """A GQ-CNN architecture.

    Attributes
    ----------
    name : str
    convs : tuple of ConvSpec
        Image stream.
    padding : {"same", "valid"}
        Convolution padding. Only ``"valid"`` architectures have an exact fully convolutional
        form (a window of a large image sees exactly what the thumbnail sees).
    image_fc : int
        Image stream's fully connected layer.
    pose_fc : int
        Pose stream's fully connected layer.
    merge_fc : int
        Merged fully connected layer before the 2-way output.
    input_px : int
        Thumbnail side in pixels.
    crop_px : int
        Side of the image crop the thumbnail was resampled from.
    pose_inputs : tuple of str
        The pose stream's inputs: :data:`POSE_INPUTS`, optionally followed by names from
        :data:`EXTRA_POSE_INPUTS`.
    depth_mode : {"pose_stream", "subtract", "offset_free"}
        ``"pose_stream"`` (the paper's): the image is normalised by global statistics and the
        gripper depth enters only through the pose stream. ``"subtract"``: the gripper depth is
        subtracted from the image first (depth relative to the contact point), and still enters
        the pose stream. ``"offset_free"``: the first convolution's kernels are constrained to
        sum to zero, so the image stream ignores a constant depth offset (what ``"subtract"``
        achieves) while a dense pass stays exact; depth enters through the pose stream.
    """

    name: str
    convs: tuple[ConvSpec, ...]
    padding: str
    image_fc: int
    pose_fc: int
    merge_fc: int
    input_px: int = 32
    crop_px: int = 96
    depth_mode: str = "pose_stream"
    pose_inputs: tuple[str, ...] = POSE_INPUTS

    def to_dict(self) -> dict:
        d = asdict(self)
        d["convs"] = [asdict(c) for c in self.convs]
        d["pose_inputs"] = list(self.pose_inputs)
        if self.pose_inputs == POSE_INPUTS:
            del d["pose_inputs"]  # the cards written before extra inputs existed
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ArchitectureSpec:
        d = dict(d)
        d["convs"] = tuple(ConvSpec(**c) for c in d["convs"])
        d["pose_inputs"] = tuple(d.get("pose_inputs", POSE_INPUTS))
        return cls(**d)

    @property
    def num_pose_inputs(self) -> int:
        return len(self.pose_inputs)

    @property
    def stride(self) -> int:
        """Total pooling stride of the image stream (thumbnail pixels)."""
        s = 1
        for c in self.convs:
            s *= c.pool
        return s

    def feature_size(self) -> int:
        """Side of the image stream's last feature map for an ``input_px`` thumbnail."""
        size = self.input_px
        for c in self.convs:
            if self.padding == "valid":
                size -= c.kernel - 1
            size //= c.pool
        if size < 1:
            raise ConfigError(f"architecture {self.name!r} shrinks a {self.input_px} px input to 0")
        return size


def _paper(name: str, norm: str) -> ArchitectureSpec:
    return ArchitectureSpec(
        name=name,
        convs=(
            ConvSpec(64, 7, 1, "none"),
            ConvSpec(64, 5, 2, norm),
            ConvSpec(64, 3, 1, "none"),
            ConvSpec(64, 3, 2, norm),
        ),
        padding="same",
        image_fc=1024,
        pose_fc=128,
        merge_fc=1024,
    )


def _cpu(
    name: str,
    widths=(16, 32, 32),
    image_fc=128,
    depth_mode="pose_stream",
    pose_inputs=POSE_INPUTS,
    crop_px=96,
) -> ArchitectureSpec:
    a, b, c = widths
    return ArchitectureSpec(
        name=name,
        convs=(ConvSpec(a, 5, 2, "bn"), ConvSpec(b, 3, 2, "bn"), ConvSpec(c, 3, 1, "bn")),
        padding="valid",
        image_fc=image_fc,
        pose_fc=16,
        merge_fc=128,
        crop_px=crop_px,
        depth_mode=depth_mode,
        pose_inputs=tuple(pose_inputs),
    )


GQCNN_30 = _paper("gqcnn-3.0", "lrn")
"""The paper's GQCNN-3.0 (DESIGN.md "Learned planner"): conv 7x7x64, conv 5x5x64 + LRN + pool,
conv 3x3x64, conv 3x3x64 + LRN + pool, fc 1024; pose fc 128; merged fc 1024; same padding."""

DEFAULT_ARCHITECTURE = "gqcnn-cpu-of"
"""The default, chosen by the ablation in the README ("GQ-CNN"): three valid-padded
convolutions with batch norm (folded into the convolutions for inference) and two 2x2 pools,
16-32-32 filters, image fc 128, pose fc 16, merged fc 128, and first-layer kernels that sum to
zero (the image stream ignores a constant depth offset; depth enters through the pose stream).
About 100 times fewer multiply-adds than ``gqcnn-3.0``. On 30,000 ``dexnet3`` training
datapoints x 3 epochs the offset-free first layer raised validation AP from 0.41 to 0.55
(image-wise) over the same network on absolute depth (``gqcnn-cpu``)."""

ARCHITECTURES: dict[str, ArchitectureSpec] = {
    s.name: s
    for s in (
        GQCNN_30,
        _cpu("gqcnn-cpu"),
        # Ablation variants (README "GQ-CNN"): available, not defaults.
        _paper("gqcnn-3.0-nolrn", "none"),
        _paper("gqcnn-3.0-bn", "bn"),
        _cpu("gqcnn-cpu-sub", depth_mode="subtract"),
        _cpu("gqcnn-cpu-of", depth_mode="offset_free"),
        _cpu("gqcnn-cpu-wide", widths=(32, 64, 64), image_fc=256),
        # Beyond the paper: the default with the grasp's distance to the visible centroid.
        _cpu(
            "gqcnn-cpu-of-c",
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS + ("centroid_distance_m",),
        ),
        # ... on a twice finer thumbnail: 32 px from a 48 px crop (about 55 mm at 0.6 m, the
        # cup's 15 mm disc 9 px wide instead of 4.5), for datasets made with --crop-px 48.
        _cpu(
            "gqcnn-cpu-of-c48",
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS + ("centroid_distance_m",),
            crop_px=48,
        ),
        # ... with how large the object looks, which a 48 px crop no longer shows.
        _cpu(
            "gqcnn-cpu-of-cr48",
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS + ("centroid_distance_m", "visible_radius_m"),
            crop_px=48,
        ),
        # ... with the footprint's full-resolution planarity, which the thumbnail's 2.5 mm
        # pixels blur (rule 23, docs/results/validation_round14_rule23.md).
        _cpu(
            "gqcnn-cpu-of-cr48-fp",
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS
            + ("centroid_distance_m", "visible_radius_m", "footprint_rms_m"),
            crop_px=48,
        ),
        # ... with twice the filters and a twice wider image fc (about 3.5 times the
        # multiply-adds): cr48 trains to 0.90 accuracy on its training set and its validation
        # set alike, so capacity, not overfitting, may be what limits it.
        _cpu(
            "gqcnn-cpu-of-cr48-wide",
            widths=(32, 64, 64),
            image_fc=256,
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS + ("centroid_distance_m", "visible_radius_m"),
            crop_px=48,
        ),
        # ... and with how large the object looks.
        _cpu(
            "gqcnn-cpu-of-cr",
            depth_mode="offset_free",
            pose_inputs=POSE_INPUTS + ("centroid_distance_m", "visible_radius_m"),
        ),
    )
}
"""Built-in architectures by name. ``fully_convolutional(model)`` gives the dense form of any
``"valid"``-padded one (the default included)."""


def get_architecture(name: str) -> ArchitectureSpec:
    """The built-in architecture called ``name``; an unknown name suggests the closest."""
    spec = ARCHITECTURES.get(name)
    if spec is None:
        hint = did_you_mean(name, ARCHITECTURES, n=2, cutoff=0.5)
        raise ConfigError(
            f"unknown GQ-CNN architecture {name!r}{hint} (known: {', '.join(ARCHITECTURES)})"
        )
    return spec


class ZeroSumConv2d(nn.Conv2d):
    """A convolution whose every kernel sums to zero (the mean is removed from the stored
    weight on the fly), so that adding a constant to a valid-padded input changes nothing."""

    def effective_weight(self) -> torch.Tensor:
        return self.weight - self.weight.mean(dim=(1, 2, 3), keepdim=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self._conv_forward(x, self.effective_weight(), self.bias)

    def to_plain(self) -> nn.Conv2d:
        """An ordinary Conv2d with the effective weight (for folding and inference)."""
        conv = nn.Conv2d(
            self.in_channels,
            self.out_channels,
            self.kernel_size,
            padding=self.padding,
            bias=self.bias is not None,
        )
        with torch.no_grad():
            conv.weight.copy_(self.effective_weight())
            if self.bias is not None:
                conv.bias.copy_(self.bias)
        return conv.train(self.training)


class GQCNN(nn.Module):
    """A GQ-CNN: thumbnail and pose input to the 2-way logits (column 1: success).

    Parameters
    ----------
    spec : ArchitectureSpec or str
        The architecture or a built-in name.

    Buffers ``image_mean``, ``image_std`` (scalars), ``pose_mean``, ``pose_std`` (2,) hold the
    input normalisation; they are saved with the weights.
    """

    def __init__(self, spec: ArchitectureSpec | str = DEFAULT_ARCHITECTURE):
        super().__init__()
        self.spec = get_architecture(spec) if isinstance(spec, str) else spec
        s = self.spec
        if s.padding not in ("same", "valid"):
            raise ConfigError(f"architecture {s.name!r}: padding {s.padding!r} is not same|valid")
        if s.depth_mode not in DEPTH_MODES:
            raise ConfigError(f"architecture {s.name!r}: depth_mode {s.depth_mode!r} is unknown")
        extra = tuple(s.pose_inputs[len(POSE_INPUTS) :])
        if tuple(s.pose_inputs[: len(POSE_INPUTS)]) != POSE_INPUTS or not set(extra) <= set(
            EXTRA_POSE_INPUTS
        ):
            raise ConfigError(
                f"architecture {s.name!r}: pose_inputs {list(s.pose_inputs)} must be "
                f"{list(POSE_INPUTS)} followed by any of {list(EXTRA_POSE_INPUTS)}"
            )
        k = s.num_pose_inputs
        layers: list[nn.Module] = []
        channels = 1
        for c in s.convs:
            if c.norm not in ("none", "lrn", "bn"):
                raise ConfigError(f"architecture {s.name!r}: norm {c.norm!r} is not none|lrn|bn")
            pad = c.kernel // 2 if s.padding == "same" else 0
            conv_type = (
                ZeroSumConv2d if (s.depth_mode == "offset_free" and not layers) else nn.Conv2d
            )
            layers.append(
                conv_type(channels, c.filters, c.kernel, padding=pad, bias=c.norm != "bn")
            )
            if c.norm == "bn":
                layers.append(nn.BatchNorm2d(c.filters))
            if c.norm == "lrn":
                # The authors' order and TF settings (radius 2, alpha 2e-5, beta 0.75, bias 1).
                layers.append(nn.ReLU(inplace=True))
                layers.append(nn.LocalResponseNorm(5, alpha=5 * 2e-5, beta=0.75, k=1.0))
                if c.pool > 1:
                    layers.append(nn.MaxPool2d(c.pool, c.pool))
            else:
                # Max-pool and ReLU commute; pooling first runs the ReLU on a quarter of the map.
                if c.pool > 1:
                    layers.append(nn.MaxPool2d(c.pool, c.pool))
                layers.append(nn.ReLU(inplace=True))
            channels = c.filters
        self.convs = nn.Sequential(*layers)
        side = s.feature_size()
        self.image_fc = nn.Linear(channels * side * side, s.image_fc)
        self.pose_fc = nn.Linear(k, s.pose_fc)
        self.merge_fc = nn.Linear(s.image_fc + s.pose_fc, s.merge_fc)
        self.out = nn.Linear(s.merge_fc, 2)
        self.register_buffer("image_mean", torch.zeros(()))
        self.register_buffer("image_std", torch.ones(()))
        self.register_buffer("pose_mean", torch.zeros(k))
        self.register_buffer("pose_std", torch.ones(k))

    def set_normalization(self, image_mean, image_std, pose_mean, pose_std) -> None:
        """Set the input statistics (image: scalars; pose: (num_pose_inputs,))."""
        with torch.no_grad():
            self.image_mean.fill_(float(image_mean))
            self.image_std.fill_(float(image_std))
            self.pose_mean.copy_(torch.as_tensor(pose_mean, dtype=torch.float32))
            self.pose_std.copy_(torch.as_tensor(pose_std, dtype=torch.float32))

    def normalize_images(self, images: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """(N, 1, H, W) raw depth to the network's image input (any H, W)."""
        if self.spec.depth_mode == "subtract":
            images = images - poses[:, 0].reshape(-1, 1, 1, 1)
        return (images - self.image_mean) / self.image_std

    def image_features(self, x: torch.Tensor) -> torch.Tensor:
        """Normalised (N, 1, 32, 32) images to the image stream's (N, image_fc) output."""
        return F.relu(self.image_fc(self.convs(x).flatten(1)))

    def head(self, image_features: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Image features and raw poses (N, num_pose_inputs) to logits (N, 2)."""
        p = F.relu(self.pose_fc((poses - self.pose_mean) / self.pose_std))
        h = F.relu(self.merge_fc(torch.cat([image_features, p], dim=1)))
        return self.out(h)

    def forward(self, images: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Logits (N, 2) of raw thumbnails (N, 32, 32) or (N, 1, 32, 32) and poses
        (N, num_pose_inputs)."""
        if images.dim() == 3:
            images = images.unsqueeze(1)
        px, k = self.spec.input_px, self.spec.num_pose_inputs
        if images.shape[1:] != (1, px, px) or poses.dim() != 2 or poses.shape[1] != k:
            raise ValueError(
                f"GQCNN({self.spec.name}) takes thumbnails (N, 1, {px}, {px}) and poses (N, {k}) "
                f"({', '.join(self.spec.pose_inputs)}), got {tuple(images.shape)} and "
                f"{tuple(poses.shape)}"
            )
        x = self.normalize_images(images, poses)
        return self.head(self.image_features(x), poses)

    def predict(self, images, poses) -> torch.Tensor:
        """Success probabilities (N,) without gradients (eval mode is the caller's job)."""
        with torch.inference_mode():
            return torch.softmax(self(images, poses), dim=1)[:, 1]


class SliceMaxPool2d(nn.Module):
    """``k x k`` max pooling with stride ``k`` (floor mode, no padding) as the element-wise
    maximum of the ``k^2`` strided slices of the map.

    The values are exactly :class:`torch.nn.MaxPool2d`'s (NaN propagates the same way); on CPU
    it is several times faster for the small maps and batches of planning
    (``benchmarks/gqcnn.py`` prints both). Inference only: its gradient splits ties where
    ``MaxPool2d`` routes them to one input, so training keeps ``MaxPool2d`` and the recorded
    training commands reproduce.
    """

    def __init__(self, kernel: int):
        super().__init__()
        self.kernel = int(kernel)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        k = self.kernel
        h, w = x.shape[-2] // k * k, x.shape[-1] // k * k
        out = x[..., 0:h:k, 0:w:k]
        for i in range(k):
            for j in range(k):
                if i or j:
                    out = torch.maximum(out, x[..., i:h:k, j:w:k])
        return out

    def extra_repr(self) -> str:
        return f"kernel={self.kernel}"


def _as_slice_pool(layer: nn.Module) -> nn.Module:
    """A plain ``MaxPool2d(k, k)`` as :class:`SliceMaxPool2d`; anything else as it is."""
    if not isinstance(layer, nn.MaxPool2d):
        return layer
    kernel, stride = layer.kernel_size, layer.stride
    if isinstance(kernel, tuple):
        if kernel[0] != kernel[1]:
            return layer
        kernel = kernel[0]
    if isinstance(stride, tuple):
        stride = stride[0] if stride[0] == stride[1] else None
    plain = layer.padding in (0, (0, 0)) and layer.dilation in (1, (1, 1))
    if stride != kernel or not plain or layer.ceil_mode or layer.return_indices:
        return layer
    return SliceMaxPool2d(kernel)


def fuse_for_inference(model: GQCNN, slice_pool: bool = True) -> GQCNN:
    """An eval-mode copy with batch norms folded into the preceding convolutions and, with
    ``slice_pool``, max pooling as :class:`SliceMaxPool2d` (the same values, faster on CPU).

    The outputs equal the eval-mode model's up to float rounding; LRN is left as it is.
    """
    import copy

    from torch.nn.utils.fusion import fuse_conv_bn_eval

    fused = copy.deepcopy(model).eval()
    layers = [m.to_plain() if isinstance(m, ZeroSumConv2d) else m for m in fused.convs]
    out: list[nn.Module] = []
    i = 0
    while i < len(layers):
        layer = layers[i]
        if (
            isinstance(layer, nn.Conv2d)
            and i + 1 < len(layers)
            and isinstance(layers[i + 1], nn.BatchNorm2d)
        ):
            out.append(fuse_conv_bn_eval(layer, layers[i + 1]))
            i += 2
            continue
        out.append(_as_slice_pool(layer) if slice_pool else layer)
        i += 1
    fused.convs = nn.Sequential(*out)
    return fused


class FullyConvolutionalGQCNN(nn.Module):
    """The dense form of a valid-padded GQ-CNN: the image stream on a whole image at once.

    The image stream's fully connected layer becomes a convolution whose kernel covers the last
    feature map, so output cell ``(i, j)`` is exactly the image stream of the ``input_px``
    window whose top-left corner is ``(i * stride, j * stride)``. The pose stream and the
    merged layers are applied per grasp afterwards (:meth:`head`), with each grasp's own pose.

    Parameters
    ----------
    model : GQCNN
        Trained thumbnail network (its weights are shared, batch norms folded).
    """

    def __init__(self, model: GQCNN):
        super().__init__()
        if model.spec.padding != "valid":
            raise ConfigError(
                f"architecture {model.spec.name!r} uses {model.spec.padding!r} padding; only "
                "'valid'-padded architectures (e.g. the default 'gqcnn-cpu-of') have an exact "
                "fully convolutional form"
            )
        if model.spec.depth_mode == "subtract":
            raise ConfigError(
                f"architecture {model.spec.name!r} subtracts each grasp's depth from its "
                "thumbnail, which a shared dense pass cannot do exactly; use a 'pose_stream' or "
                "'offset_free' architecture for the fully convolutional form"
            )
        self.model = fuse_for_inference(model)
        self.spec = model.spec
        fc = self.model.image_fc
        side = self.spec.feature_size()
        channels = self.spec.convs[-1].filters
        self.image_conv = nn.Conv2d(channels, fc.out_features, side)
        with torch.no_grad():
            self.image_conv.weight.copy_(fc.weight.reshape(fc.out_features, channels, side, side))
            self.image_conv.bias.copy_(fc.bias)
        self.eval()

    @property
    def stride(self) -> int:
        return self.spec.stride

    def dense_features(self, images: torch.Tensor) -> torch.Tensor:
        """Image-stream features of every window.

        Parameters
        ----------
        images : (B, 1, H, W) float32
            Raw depth images at thumbnail resolution (H, W >= input_px).

        Returns
        -------
        features : (B, image_fc, h, w) float32
            ``h = (H - input_px) // stride + 1``.
        """
        m = self.model
        x = (images - m.image_mean) / m.image_std
        return F.relu(self.image_conv(m.convs(x)))

    def head(self, image_features: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Success probabilities (N,) of gathered features (N, image_fc) and raw poses
        (N, num_pose_inputs)."""
        return torch.softmax(self.model.head(image_features, poses), dim=1)[:, 1]


def fully_convolutional(model: GQCNN) -> FullyConvolutionalGQCNN:
    """The fully convolutional form of ``model`` (see :class:`FullyConvolutionalGQCNN`)."""
    return FullyConvolutionalGQCNN(model)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def count_macs(spec: ArchitectureSpec) -> int:
    """Multiply-adds of one thumbnail's forward pass (convolutions and linear layers)."""
    size, channels, macs = spec.input_px, 1, 0
    for c in spec.convs:
        out = size if spec.padding == "same" else size - c.kernel + 1
        macs += out * out * c.kernel * c.kernel * channels * c.filters
        size, channels = out // c.pool, c.filters
    macs += size * size * channels * spec.image_fc
    macs += spec.num_pose_inputs * spec.pose_fc
    macs += (spec.image_fc + spec.pose_fc) * spec.merge_fc + spec.merge_fc * 2
    return macs

"""The networks: the paper's CNN1 and CNN2 (section 3) and the depth-aware CNN3, built from a config so size and
map resolution are choices (methods.registry.build_model).

CNN1 and CNN2 keep the paper's layer structure; the map size and `stages` (x2 steps, the paper's 5) set the base
grid (height / 2^stages x width / 2^stages: the paper's 8 x 16 at 256 x 512, or at 64 x 128 with 3 stages),
`width` the convolution channels and `fc_out` the fully connected output.
"""
from __future__ import annotations

import torch
from torch import nn

STAGES = 5  # the paper's x2 upsamplings (CNN1, CNN2 decoder) and max-poolings (CNN2 encoder): base grid = size / 32
PADDINGS = ("zeros", "circular")  # how 3x3 convolutions pad across the longitude seam


class LongitudeWrap(nn.Module):
    """Pads a latlong feature map by one column on each side, circularly (the left and right edges are
    neighbours on the sphere); the convolution after it pads latitude with zeros. A declared deviation
    from the paper's zero padding, chosen by `padding="circular"`."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x[..., -1:], x, x[..., :1]], dim=-1)


def _conv3x3(channels: int, out: int, padding: str) -> list[nn.Module]:
    """A 3x3 convolution that keeps the map size, padded as `padding` says (see PADDINGS)."""
    if padding not in PADDINGS:
        raise ValueError(f"unknown padding '{padding}' (one of {PADDINGS})")
    if padding == "zeros":
        return [nn.Conv2d(channels, out, 3, padding=1)]
    return [LongitudeWrap(), nn.Conv2d(channels, out, 3, padding=(1, 0))]


def _fc_stack(in_features: int, out_features: int) -> nn.Sequential:
    """Four fully connected layers, each followed by ReLU, widening geometrically to out_features."""
    sizes = [in_features] + [max(out_features // 2 ** (3 - k), 4) for k in range(4)]
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


def _base_grid(height: int, fc_out: int, stages: int) -> tuple[int, int, int]:
    if not 1 <= stages <= STAGES:
        raise ValueError(f"stages {stages} must be within 1..{STAGES} (the paper's layer count has {STAGES} x2 steps)")
    if height % 2**stages:
        raise ValueError(f"map height {height} must be a multiple of {2 ** stages} ({stages} stages)")
    bh, bw = height // 2**stages, 2 * height // 2**stages
    if fc_out % (bh * bw):
        raise ValueError(f"fc_out {fc_out} must be a multiple of the base grid {bh}x{bw}={bh * bw}")
    return fc_out // (bh * bw), bh, bw


class CNN1(nn.Module):
    """Point -> map (paper section 3.1): 4 FC layers to fc_out values, reshaped to the base grid, then 16
    convolutions with batch norm and ReLU and a x2 upsampling after every third (after the first `stages`
    thirds: fewer stages, a finer base grid, the same layers). The last convolution maps to RGB with a ReLU
    and no batch norm (normalising the output image would fight the target)."""

    def __init__(self, in_features: int, height: int, width: int = 48, fc_out: int = 384, padding: str = "zeros",
                 stages: int = STAGES):
        super().__init__()
        self.base = _base_grid(height, fc_out, stages)
        self.fc = _fc_stack(in_features, fc_out)
        layers: list[nn.Module] = []
        channels = self.base[0]
        for k in range(16):
            last = k == 15
            out = 3 if last else width
            layers += _conv3x3(channels, out, padding)
            layers += [nn.ReLU(inplace=True)] if last else [nn.BatchNorm2d(out), nn.ReLU(inplace=True)]
            if k % 3 == 2 and k // 3 < stages:
                layers.append(nn.Upsample(scale_factor=2, mode="nearest"))
            channels = out
        self.conv = nn.Sequential(*layers)

    def forward(self, coords: torch.Tensor) -> torch.Tensor:
        return self.conv(self.fc(coords).reshape(-1, *self.base))


class CNN2(nn.Module):
    """The probe maps of a simplex + their IDW weights -> map (paper section 3.2.1, for a triangle's three
    probes; a tetrahedron's four in a volume): a shared encoder of 5 convolutions with max-pooling applied to
    each probe; the weights through 4 FC layers and 5 convolutions; a decoder of 7 convolutions with a x2
    upsampling after each but the last two. ReLU after every layer. With fewer `stages`, only the first
    `stages` encoder convolutions pool and decoder convolutions upsample.

    Its convolutions and FC layers start from He initialisation (the paper names none): under torch's default
    the 12 ReLU layers without normalisation between the probes and the output shrink the probes' signal
    so far that the output at the start hardly depends on them (by ~2e-5 of its mean), and the network learns
    the mean map of its samples, a near-uniform blur.

    `residual` (a declared deviation from the paper): the decoder's last convolution, zero at the start and
    without its ReLU, adds a correction to the IDW blend of the input maps, so the network starts as IDW
    (as CNN3 starts as the warp) instead of from a uniform map."""

    def __init__(self, in_features: int, height: int, width: int = 48, fc_out: int = 384, padding: str = "zeros",
                 stages: int = STAGES, residual: bool = False):
        """`in_features`: the coordinate count d of the scene; it blends the d + 1 probes of a simplex."""
        super().__init__()
        self.probes = probes = in_features + 1
        self.base = _base_grid(height, fc_out, stages)
        self.residual = residual
        encoder: list[nn.Module] = []
        channels = 3
        for k in range(STAGES):
            encoder += [*_conv3x3(channels, width, padding), nn.ReLU(inplace=True)]
            encoder += [nn.MaxPool2d(2)] if k < stages else []
            channels = width
        self.encoder = nn.Sequential(*encoder)
        self.weights_fc = _fc_stack(probes, fc_out)
        weight_convs: list[nn.Module] = []
        channels = self.base[0]
        for _ in range(5):
            weight_convs += [*_conv3x3(channels, width, padding), nn.ReLU(inplace=True)]
            channels = width
        self.weights_conv = nn.Sequential(*weight_convs)
        decoder: list[nn.Module] = []
        channels = (probes + 1) * width
        for k in range(7):
            last = k == 6
            decoder += _conv3x3(channels, 3 if last else width, padding)
            decoder += [] if last and residual else [nn.ReLU(inplace=True)]
            if k < stages:
                decoder.append(nn.Upsample(scale_factor=2, mode="nearest"))
            channels = width
        self.decoder = nn.Sequential(*decoder)
        for layer in self.modules():
            if isinstance(layer, (nn.Conv2d, nn.Linear)):
                nn.init.kaiming_normal_(layer.weight, nonlinearity="relu")
                nn.init.zeros_(layer.bias)
        if residual:
            nn.init.zeros_(self.decoder[-1].weight)

    def forward(self, probes: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """probes (batch, probes, 3, h, w), weights (batch, probes) -> (batch, 3, h, w)."""
        batch = probes.shape[0]
        encoded = self.encoder(probes.flatten(0, 1))
        return self._decode(encoded.reshape(batch, -1, *encoded.shape[2:]), weights, probes if self.residual else None)

    def forward_indexed(self, probe_maps: torch.Tensor, simplices: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """forward(probe_maps[simplices], weights), encoding each probe the batch uses once: a training batch
        draws its probes x batch slots from a scene's few probes, so most are repeats (the encoder has no
        batch norm, so a probe's encoding does not depend on the batch). probe_maps (n, 3, h, w), simplices
        (batch, probes) indices into them."""
        used, inverse = torch.unique(simplices, return_inverse=True)
        return self._decode(self.encoder(probe_maps[used])[inverse].flatten(1, 2), weights,
                            probe_maps[simplices] if self.residual else None)

    def _decode(self, encoded: torch.Tensor, weights: torch.Tensor, probes: torch.Tensor | None) -> torch.Tensor:
        """The probes' encodings (batch, probes x width, h', w') and the weights -> the map; `probes` (batch,
        probes, 3, h, w) only for a residual network (None otherwise)."""
        weight_features = self.weights_conv(self.weights_fc(weights).reshape(-1, *self.base))
        decoded = self.decoder(torch.cat([encoded, weight_features], dim=1))
        if not self.residual:
            return decoded
        return (weights[:, :, None, None, None] * probes).sum(dim=1) + decoded


class CNN3(nn.Module):
    """Reprojected probes -> map (beyond the paper; see reproject.py): a U-Net over the warp's features that
    predicts a correction to the reprojected map, which is its first three input channels. It only has to
    fill holes and mend silhouettes, not learn parallax, and its skip connections keep the warp's detail.
    Each level: two 3x3 convolutions with ReLU; 2x2 max-pooling down, nearest x2 upsampling up."""

    LEVELS = 3

    def __init__(self, in_features: int, height: int, width: int = 16, fc_out: int | None = None,
                 padding: str = "zeros"):
        """`in_features`: the warp's feature channels; `fc_out` is unused (no fully connected stack)."""
        super().__init__()
        if height % 2**self.LEVELS:
            raise ValueError(f"map height {height} must be a multiple of {2 ** self.LEVELS}")

        def block(a: int, b: int) -> nn.Sequential:
            return nn.Sequential(*_conv3x3(a, b, padding), nn.ReLU(inplace=True),
                                 *_conv3x3(b, b, padding), nn.ReLU(inplace=True))

        sizes = [width * 2**k for k in range(self.LEVELS + 1)]
        self.down = nn.ModuleList([block(in_features, sizes[0])] +
                                  [block(a, b) for a, b in zip(sizes[:-1], sizes[1:])])
        self.up = nn.ModuleList([block(b + a, a) for a, b in zip(sizes[:-1], sizes[1:])])
        self.pool, self.upsample = nn.MaxPool2d(2), nn.Upsample(scale_factor=2, mode="nearest")
        self.head = nn.Conv2d(width, 3, 1)
        nn.init.zeros_(self.head.weight)  # starts as the reprojection itself; training can only add to it
        nn.init.zeros_(self.head.bias)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return features[:, :3] + self.correction(features)

    def correction(self, features: torch.Tensor) -> torch.Tensor:
        """What the network adds to the reprojected map (batch, 3, h, w)."""
        skips, x = [], features
        for k, block in enumerate(self.down):
            x = block(x if k == 0 else self.pool(x))
            skips.append(x)
        for block, skip in zip(reversed(self.up), reversed(skips[:-1])):
            x = block(torch.cat([self.upsample(x), skip], dim=1))
        return self.head(x)


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())

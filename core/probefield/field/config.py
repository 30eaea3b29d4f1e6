"""Field configuration: a pydantic model per concern, and the `default` / `paper` presets.

`paper` is the reference iMAP-style configuration of the CoRL 2022 system (4x256 MLP,
Gaussian positional embedding 96/std 30, 32+5 samples per ray, 180 rays per frame); the
default is ours, chosen by measurement (docs/performance.md) for a 2-core CPU.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class EncodingConfig(_Model):
    kind: Literal["gaussian"] = "gaussian"
    size: int = Field(64, ge=4, le=512, description="Number of random Fourier features.")
    std: float = Field(30.0, gt=0, description="Std of the random projection (on x/scale).")
    scale: float = Field(10.0, gt=0, description="Points are divided by this before encoding.")
    seed: int = 0


class NetworkConfig(_Model):
    hidden: int = Field(64, ge=8, le=1024)
    layers: int = Field(4, ge=1, le=12, description="Hidden layers of the shared trunk.")
    skip: int | None = Field(2, description="Concatenate the encoding again after this layer.")
    density_scale: float = Field(10.0, gt=0, description="Multiplies the activated density.")
    density_activation: Literal["softplus", "relu"] = Field(
        "softplus", description="relu as in iMAP can die (zero density, zero gradient) early "
        "in training; softplus cannot.",
    )


class SamplingConfig(_Model):
    """Training uses the measured depth: samples in free space and around the surface."""

    near: float = Field(0.15, gt=0)
    far: float = Field(3.5, gt=0)
    stratified: int = Field(4, ge=0, le=256, description="Stratified samples in [near, far].")
    surface: int = Field(4, ge=0, le=64, description="Samples within depth +- surface_band.")
    surface_band: float = Field(0.05, gt=0)
    render_samples: int = Field(6, ge=1, le=256, description="Samples per ray at render time.")
    render_band: float = Field(0.03, gt=0, description="Half width around the found surface.")


class TrainingConfig(_Model):
    rays_per_iteration: int = Field(1024, ge=16)
    lr: float = Field(3e-3, gt=0)
    weight_decay: float = Field(1.3e-2, ge=0)
    colour_weight: float = 5.0
    semantic_weight: float = 8.0
    window: int = Field(5, ge=1, description="Keyframes per iteration (by loss + latest two).")
    latest: int = Field(2, ge=0)
    dense_label_iterations: int = Field(
        40, ge=0, description="After a new label, semantic loss every iteration this long..."
    )
    label_every: int = Field(5, ge=1, description="...then every this many iterations.")
    continuous_label_every: int = Field(
        1, ge=1, description="Once a continuous head has a label, semantic loss every this "
        "many iterations instead. Its value rides on features the geometry keeps moving; "
        "corrected every 5th step, the heavy box's rendered profile swung by +-2 N from one "
        "100 steps to the next (mean error 0.17-0.32), every step 0.06-0.10.",
    )
    pixels_per_label: int = Field(10, ge=1, description="Pixels sampled around each label.")
    mask_pixels: int = Field(
        16, ge=1, description="Pixels drawn from each mask label per label step; few, so a "
        "large automatic mask (the table) does not outweigh the measured labels.",
    )
    label_radius_px: float = Field(3.0, ge=0)
    block: int = Field(8, ge=1, description="Active sampling block size (pixels).")


class KeyframeConfig(_Model):
    probe_pixels: int = Field(200, ge=16)
    inlier_ratio: float = Field(0.1, gt=0, description="|D - D_hat| / D below this is explained.")
    min_explained: float = Field(0.65, gt=0, le=1, description="Below this, a new keyframe.")
    max_keyframes: int = Field(64, ge=1)


class FieldConfig(_Model):
    preset: str = "default"
    device: str = Field("cpu", description="'cpu', 'cuda' or 'cuda:N'.")
    threads: int | None = Field(None, ge=1, description="torch CPU threads; None leaves torch's.")
    encoding: EncodingConfig = Field(default_factory=EncodingConfig)
    network: NetworkConfig = Field(default_factory=NetworkConfig)
    sampling: SamplingConfig = Field(default_factory=SamplingConfig)
    training: TrainingConfig = Field(default_factory=TrainingConfig)
    keyframes: KeyframeConfig = Field(default_factory=KeyframeConfig)


def preset(name: str, **overrides: object) -> FieldConfig:
    """`default` or `paper`, with top-level fields overridden (e.g. device='cuda')."""
    if name == "default":
        config = FieldConfig()
    elif name == "paper":
        config = FieldConfig(
            preset="paper",
            encoding=EncodingConfig(size=96, std=30.0, scale=10.0),
            network=NetworkConfig(hidden=256, layers=4, skip=2, density_scale=10.0,
                                  density_activation="relu"),
            sampling=SamplingConfig(stratified=32, surface=5, surface_band=0.05,
                                    render_samples=37),
            training=TrainingConfig(rays_per_iteration=180 * 5, lr=1.4e-3, weight_decay=1.3e-2,
                                    label_every=15),
        )
    else:
        raise ValueError(f"unknown field preset {name!r}; known: default, paper")
    return config.model_copy(update=overrides)

"""Sensor models: what a real TALOS would measure, not what the simulator knows.

Joint encoders get a fixed per-joint bias (calibration error) plus white noise, so
kinematics alone misplaces a held object by a few millimeters (why the paper needs
color ICP).  The depth camera gets axial noise growing with distance, disparity
quantization and dropped pixels at grazing angles (structured-light sensors lose
those); the color image gets pixel noise; each wrist force/torque sensor gets white noise
per axis, of the order of a wrist sensor's resolution.
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class SensorConfig:
    seed: int = 0                        # seeds the per-joint bias (the robot's calibration)
    joint_noise_std: float = 2e-4        # rad, white encoder noise per sample
    joint_bias_std: float = 1.5e-3       # rad, per-joint constant bias
    depth_noise: bool = True
    depth_sigma_base: float = 0.0012     # m, axial noise at 0.4 m ...
    depth_sigma_quad: float = 0.0019     # ... plus this * (z - 0.4)^2 (Nguyen et al. 2012)
    depth_quantization: float = 0.0015   # m, disparity step at 1 m (grows with z^2); 0 = off
    grazing_angle_deg: float = 78.0      # drop pixels whose surface is seen more obliquely
    depth_dropout: float = 0.002         # fraction of random missing pixels
    rgb_noise_std: float = 3.0           # color noise (0..255 scale); 0 = off
    width: int = 320
    height: int = 240
    max_range: float = 1.5               # m, farther pixels are dropped
    ft_force_noise_std: float = 0.3      # N, wrist F/T white noise per force axis and sample; 0 = off
    ft_torque_noise_std: float = 0.02    # N*m, the same per torque axis


class JointEncoders:
    """Measured joint positions: truth + fixed bias + white noise."""

    def __init__(self, names: list[str], config: SensorConfig):
        self.names = list(names)
        self.config = config
        bias_rng = np.random.default_rng(config.seed + 7919)
        self.bias = bias_rng.normal(0.0, config.joint_bias_std, len(self.names))
        self.rng = np.random.default_rng(config.seed)

    def reseed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def measure(self, true_positions: np.ndarray) -> np.ndarray:
        noise = self.rng.normal(0.0, self.config.joint_noise_std, len(self.names)) \
            if self.config.joint_noise_std > 0 else 0.0
        return np.asarray(true_positions, float) + self.bias + noise


class NoiseBank:
    """Gaussian samples drawn once; each image takes a window at a random offset.

    Drawing 230 k normals per color image costs milliseconds; a window into a bank
    of 2^21 samples is as good for sensor noise and keeps captures fast."""

    def __init__(self, seed: int, size: int = 1 << 21):
        self.samples = np.random.default_rng(seed).standard_normal(size, dtype=np.float32)

    def draw(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        n = int(np.prod(shape))
        if n > len(self.samples):
            return rng.standard_normal(shape, dtype=np.float32)
        start = int(rng.integers(0, len(self.samples) - n + 1))
        return self.samples[start:start + n].reshape(shape)


_BANK: NoiseBank | None = None


def _bank() -> NoiseBank:
    global _BANK
    if _BANK is None:
        _BANK = NoiseBank(12345)
    return _BANK


def depth_normals_cos(depth: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """|cos| of the angle between each pixel's viewing ray and its surface normal (from depth).

    With P = z (a, b, 1), a = (u - cx) / fx, b = (v - cy) / fy, the normal is proportional to
    (-fx z_u, -fy z_v, fx a z_u + fy b z_v + z) and its dot product with the ray is z."""
    z = depth.astype(np.float32, copy=False)
    h, w = z.shape
    zu = np.zeros_like(z)
    zv = np.zeros_like(z)
    zu[:, 1:-1] = 0.5 * (z[:, 2:] - z[:, :-2])
    zv[1:-1] = 0.5 * (z[2:] - z[:-2])
    a = ((np.arange(w, dtype=np.float32) - cx) / fx)[None, :]
    b = ((np.arange(h, dtype=np.float32) - cy) / fy)[:, None]
    nx, ny = fx * zu, fy * zv
    nz = a * nx + b * ny + z
    norm_n = np.sqrt(nx * nx + ny * ny + nz * nz)
    norm_r = np.sqrt(a * a + b * b + 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.abs(z) / (norm_n * norm_r)
    c[~np.isfinite(c)] = 0.0
    return c


def corrupt_depth(depth: np.ndarray, K: np.ndarray, config: SensorConfig, rng: np.random.Generator,
                  valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noisy depth and the mask of pixels the sensor returns."""
    z = depth.copy()
    ok = valid.copy()
    if not config.depth_noise:
        return z, ok
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    big = np.where(ok, z, 0.0)
    # Depth discontinuities (object against the far background) count as grazing too.
    cos = depth_normals_cos(np.where(ok, z, 10.0 * max(float(big.max()), 1.0)), fx, fy, cx, cy)
    ok &= cos > np.cos(np.deg2rad(config.grazing_angle_deg))
    if config.depth_dropout > 0:
        ok &= rng.random(z.shape) >= config.depth_dropout
    sigma = config.depth_sigma_base + config.depth_sigma_quad * (z - 0.4) ** 2
    z = z + _bank().draw(rng, z.shape) * sigma.astype(np.float32)
    if config.depth_quantization > 0:
        step = config.depth_quantization * z ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(step > 0, np.round(z / step) * step, z)
    return z, ok


def corrupt_rgb(rgb: np.ndarray, config: SensorConfig, rng: np.random.Generator) -> np.ndarray:
    if config.rgb_noise_std <= 0:
        return rgb
    noisy = rgb.astype(np.float32) + np.float32(config.rgb_noise_std) * _bank().draw(rng, rgb.shape)
    return np.clip(noisy, 0, 255).astype(np.uint8)


def noisy_wrench(force: np.ndarray, torque: np.ndarray, config: SensorConfig,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A wrist F/T reading: truth + white noise (from an RNG of its own, so that the other
    sensors' draws do not depend on how often the wrists are read)."""
    f, t = np.array(force, float), np.array(torque, float)
    if config.ft_force_noise_std > 0:
        f += rng.normal(0.0, config.ft_force_noise_std, 3)
    if config.ft_torque_noise_std > 0:
        t += rng.normal(0.0, config.ft_torque_noise_std, 3)
    return f, t

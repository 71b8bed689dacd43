"""What a real camera does to the ideal render: lens distortion, defocus, vignetting, exposure and
white balance, shot and read noise, JPEG.

The renderer gives a pinhole image on a slightly larger canvas with the same focal length;
``CameraModel.apply`` warps it through Brown-Conrady distortion into the nominal image, then
runs the sensor chain in linear light. Masks and depth go through the same warp (nearest
neighbour) so the ground truth stays aligned with the pixels. Every random draw comes from
the Generator passed in.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import cv2
import numpy as np

from weldmap.io.camera import PinholeCamera


@dataclass(frozen=True)
class CameraModel:
    """Imperfections of one camera; the defaults are those of a good smartphone main camera.

    distortion: OpenCV (k1, k2, p1, p2, k3) of the lens, mild barrel as phone lenses have after
    their own correction. defocus_sigma_px: Gaussian blur of a slightly defocused lens.
    vignetting: relative fall-off of brightness in the image corners (0 = none).
    exposure_jitter: relative standard deviation of the exposure from shot to shot (auto-exposure).
    white_balance_jitter: relative standard deviation of each colour channel's gain.
    full_well_electrons: electrons at full scale; shot noise is Poisson in electrons (see sensor_noise).
    read_noise_electrons: Gaussian read noise. jpeg_quality: 1-100, None writes PNG (lossless).
    exposure_time_s: shutter time; moving captures blur over it.
    """

    distortion: tuple[float, float, float, float, float] = (-0.045, 0.015, 0.0004, -0.0003, 0.0)
    defocus_sigma_px: float = 0.0
    vignetting: float = 0.2
    exposure_jitter: float = 0.06
    white_balance_jitter: float = 0.03
    full_well_electrons: float = 5000.0
    read_noise_electrons: float = 2.5
    jpeg_quality: int | None = 92
    exposure_time_s: float = 0.008

    @property
    def is_ideal(self) -> bool:
        return self == IDEAL

    def with_noise_scale(self, scale: float) -> CameraModel:
        """The same camera with its sensor noise (shot and read, relative to the signal) times
        ``scale``: a smaller or noisier sensor. 0 removes the noise."""
        if scale < 0:
            raise ValueError(f"noise scale {scale} must be >= 0")
        if scale == 0:
            return replace(self, full_well_electrons=np.inf, read_noise_electrons=0.0)
        # shot noise relative to the signal goes as 1/sqrt(full well); read noise relative to it
        # as read/full well
        return replace(self, full_well_electrons=self.full_well_electrons / scale**2,
                       read_noise_electrons=self.read_noise_electrons / scale)

    def lens(self, pinhole: PinholeCamera) -> PinholeCamera:
        """The nominal camera with this lens's distortion: what cameras.json describes."""
        return replace(pinhole, distortion=tuple(float(k) for k in self.distortion))


IDEAL = CameraModel(distortion=(0.0, 0.0, 0.0, 0.0, 0.0), defocus_sigma_px=0.0, vignetting=0.0, exposure_jitter=0.0,
                    white_balance_jitter=0.0, full_well_electrons=np.inf, read_noise_electrons=0.0,
                    jpeg_quality=None, exposure_time_s=0.008)
REALISTIC = CameraModel()
CAMERA_PRESETS = {"ideal": IDEAL, "realistic": REALISTIC}


@dataclass(frozen=True)
class LensWarp:
    """Pixel maps from the distorted nominal image into the padded pinhole render.

    map_x, map_y: (H, W) float32 source coordinates for cv2.remap; pad_px: the render's margin.
    """

    map_x: np.ndarray
    map_y: np.ndarray
    pad_px: int


def required_padding_px(camera: PinholeCamera) -> int:
    """Margin the pinhole render needs so that every distorted pixel samples inside it."""
    w, h = camera.width_px, camera.height_px
    border = np.concatenate([np.stack([np.arange(w), np.zeros(w)], 1), np.stack([np.arange(w), np.full(w, h - 1)], 1),
                             np.stack([np.zeros(h), np.arange(h)], 1), np.stack([np.full(h, w - 1), np.arange(h)], 1)])
    src = _undistorted_pixels(camera, border.astype(np.float64))
    outside = np.max(np.concatenate([-src[:, 0], src[:, 0] - (w - 1), -src[:, 1], src[:, 1] - (h - 1)]))
    return int(np.ceil(max(outside, 0.0))) + 2


def _undistorted_pixels(camera: PinholeCamera, pixels: np.ndarray) -> np.ndarray:
    """Where each distorted pixel's ray lands in the ideal pinhole image of the same K."""
    # the iterative inversion, run to convergence (the default stops after 5 iterations)
    pts = cv2.undistortPoints(pixels.reshape(-1, 1, 2), camera.K, np.asarray(camera.distortion), R=None, P=camera.K,
                              criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10))
    return pts.reshape(-1, 2)


def lens_warp(camera: PinholeCamera, pad_px: int) -> LensWarp:
    """Maps for a camera whose distortion is camera.distortion, from a render padded by pad_px."""
    w, h = camera.width_px, camera.height_px
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    src = _undistorted_pixels(camera, np.stack([u.ravel(), v.ravel()], 1)) + pad_px
    return LensWarp(src[:, 0].reshape(h, w).astype(np.float32), src[:, 1].reshape(h, w).astype(np.float32), pad_px)


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def _linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def warp_nearest(image: np.ndarray, warp: LensWarp) -> np.ndarray:
    """A label or depth image through the lens, without mixing values."""
    return cv2.remap(image, warp.map_x, warp.map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)


@functools.lru_cache(maxsize=4)
def _vignetting(h: int, w: int, amount: float) -> np.ndarray:
    """(h, w) float32 brightness fall-off towards the corners, by amount at the corners."""
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    return (1.0 - amount * r2).astype(np.float32)


def apply_camera(model: CameraModel, rgb_linear_padded: np.ndarray, warp: LensWarp,
                 rng: np.random.Generator) -> np.ndarray:
    """The camera's 8-bit sRGB image from a padded pinhole render in linear light (H', W', 3) float.

    Order follows the light: lens (distortion, defocus, vignetting), then exposure and white
    balance, then the sensor's shot and read noise, then the sRGB encoding.
    """
    img = cv2.remap(rgb_linear_padded.astype(np.float32), warp.map_x, warp.map_y, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    if model.defocus_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), model.defocus_sigma_px)
    h, w = img.shape[:2]
    if model.vignetting > 0:
        img *= _vignetting(h, w, model.vignetting)[..., None]
    gain = (1.0 + model.exposure_jitter * rng.standard_normal()) * \
        (1.0 + model.white_balance_jitter * rng.standard_normal(3))
    img = img * gain.astype(np.float32)
    if np.isfinite(model.full_well_electrons):
        img = sensor_noise(np.clip(img, 0.0, None) * model.full_well_electrons, model.read_noise_electrons,
                           rng) / model.full_well_electrons
    return srgb_uint8(img)


POISSON_BELOW_ELECTRONS = 100.0
"""Shot noise is drawn from the Poisson law where a pixel holds fewer electrons than this, and
from its Gaussian limit (the same mean and variance) above, where the Poisson law's skew, under a
tenth of its spread, is lost in the read noise and the 8-bit encoding; the Poisson draw was half
of the camera model's cost, a quarter second for every image of 1920 x 1080."""


def sensor_noise(electrons: np.ndarray, read_noise_electrons: float, rng: np.random.Generator) -> np.ndarray:
    """The electrons (float32) a pixel of ``electrons`` expected ones reads: shot noise, then read noise."""
    electrons = electrons.astype(np.float32)
    noisy = electrons + np.sqrt(electrons + np.float32(read_noise_electrons**2)) * \
        rng.standard_normal(electrons.shape, dtype=np.float32)
    few = electrons < POISSON_BELOW_ELECTRONS
    if few.any():
        noisy[few] = rng.poisson(electrons[few]) + rng.normal(0.0, read_noise_electrons, int(few.sum()))
    return noisy


def srgb_uint8(linear: np.ndarray) -> np.ndarray:
    """Linear light in [0, 1] as 8-bit sRGB."""
    return (np.clip(_linear_to_srgb(linear), 0, 1) * 255 + 0.5).astype(np.uint8)


_LINEAR_OF_UINT8 = _srgb_to_linear(np.arange(256, dtype=np.float32) / 255.0).astype(np.float32)
"""Linear light of every 8-bit sRGB value: a lookup, the same values as the formula per pixel."""


def linear_light(rgb_uint8: np.ndarray) -> np.ndarray:
    """The renderer's sRGB output as linear light, float32 in [0, 1]."""
    return _LINEAR_OF_UINT8[rgb_uint8]


def encode(model: CameraModel, rgb: np.ndarray) -> tuple[bytes, str]:
    """Image file bytes and extension: JPEG at the model's quality, or PNG for the ideal camera."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if model.jpeg_quality is None:
        ok, buf = cv2.imencode(".png", bgr)
        ext = ".png"
    else:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(model.jpeg_quality)])
        ext = ".jpg"
    if not ok:
        raise RuntimeError("OpenCV could not encode the image")
    return buf.tobytes(), ext

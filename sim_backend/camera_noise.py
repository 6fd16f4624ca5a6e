"""The ZED 2i's stereo depth errors on a true depth image: flying pixels, disparity noise, range holes, dropout."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.special import ndtri

from sim_backend.camera_depth import MAX_RANGE_M, MIN_RANGE_M

ZED_BASELINE_M = 0.12  # ZED 2i stereo baseline
#: A neighbour farther by more than max(this, this·z) makes a pixel a depth edge (flying pixel
#: candidate): a stereo matching window of a few pixels straddles such a step.
EDGE_JUMP_M = 0.05
EDGE_JUMP_REL = 0.05
#: A flying pixel's disparity mixes in at most this share of the far surface's: mixes beyond half
#: way fail the ZED's confidence filter.
MAX_FLYING_MIX = 0.5
#: The per-pixel disparity noise and dropout draws are 16-bit words of the generator's raw
#: output (four per 64-bit word): a normal draw is the word's quantile of N(0, 1)
#: (:func:`normal_levels`), a dropout draw compares the word with ``dropout``·2¹⁶. About 5× faster
#: than ``standard_normal`` + ``random`` for a frame (the draws were 40 % of a GL frame).
DRAW_LEVELS = 1 << 16


def normal_levels(levels: int = DRAW_LEVELS) -> npt.NDArray[np.float64]:
    """``levels`` equiprobable values of N(0, 1): the quantiles at (k + ½)/levels, scaled to unit
    variance (the unscaled set lacks the tails beyond ±4.3σ, 2·10⁻⁵ of the variance at 2¹⁶)."""
    q = ndtri((np.arange(levels) + 0.5) / levels)
    return q / np.sqrt(np.mean(q * q))


DepthArray = npt.NDArray[np.float32]
IndexArray = npt.NDArray[np.intp]


class StereoNoise:
    """Turns a true depth image (depth along the optical axis, 0 = no surface) into the pixels a
    ZED 2i reports and their measured depth.

    Per frame, in order:

    1. *Flying pixels*: a pixel whose farthest 4-neighbour is farther by more than
       max(5 cm, 5 %) is a depth edge; with probability ``flying_prob`` its disparity becomes a
       mix (share α ~ U(0, 0.5) of the far neighbour) of the two surfaces' disparities.
    2. *Range*: pixels outside [0.3, 20] m (or without a surface) are holes.
    3. *Disparity noise*: the disparity f·b/z gets Gaussian noise of ``disparity_noise_px``
       (so σz ≈ z²σd/(f·b)); a non-positive disparity is a hole.
    4. *Dropout*: a share ``dropout`` of the remaining pixels is lost at random.

    float32 arithmetic with buffers reused between frames (one frame at a time per instance).
    Steps 3 and 4 draw 16-bit words (:data:`DRAW_LEVELS`): the noise is a normal quantised to
    2¹⁶ levels (|ε| ≤ 4.33σ), the dropout share is ``dropout`` to 1.5·10⁻⁵.
    """

    def __init__(
        self,
        width: int,
        height: int,
        focal_px: float,
        rng: np.random.Generator,
        *,
        disparity_noise_px: float,
        dropout: float,
        flying_prob: float,
        baseline_m: float = ZED_BASELINE_M,
    ) -> None:
        if not 0.0 <= dropout <= 1.0:
            raise ValueError(f"dropout must be within [0, 1], got {dropout}")
        self.width, self.height = width, height
        self.fb = np.float32(focal_px * baseline_m)  # disparity (px) · depth (m)
        self.rng = rng
        self.sigma_px = float(disparity_noise_px)
        self.dropout, self.flying_prob = float(dropout), float(flying_prob)
        n = width * height
        self._pad = np.zeros((height + 2, width + 2), dtype=np.float32)  # 0 border: no surface
        self._far = np.empty((height, width), dtype=np.float32)
        self._tmp = np.empty((height, width), dtype=np.float32)
        self._mask = np.empty((height, width), dtype=bool)
        self._mask2 = np.empty((height, width), dtype=bool)
        self._z = np.empty(n, dtype=np.float32)  # depth after flying pixels
        self._keep, self._keep2 = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        self._disp = np.empty(n, dtype=np.float32)
        self._noise = np.empty(n, dtype=np.float32)
        self._levels = (normal_levels() * self.sigma_px).astype(np.float32)  # noise (px) per word
        self._drop_below = np.uint32(round(self.dropout * DRAW_LEVELS))  # a word below it is dropped

    def measure(self, z_true: DepthArray) -> tuple[IndexArray, DepthArray]:
        """Measured pixels of ``z_true`` (H·W,): their flat indices (ascending, a new array) and
        measured depth along the optical axis (a new array too)."""
        z = self._flying_pixels(z_true)
        n = len(z)
        disp = self._disp
        with np.errstate(divide="ignore"):  # no surface (0): inf, a hole below
            np.divide(self.fb, z, out=disp)  # disparity (px), every pixel: one compaction at the end
        words = self.rng.bit_generator.random_raw((n + 1) // 2).view(np.uint16)  # ≥ 2n words
        # mode "clip" (never needed: every word is a level): "raise" makes take ~4× slower here
        disp += np.take(self._levels, words[:n], out=self._noise, mode="clip")
        keep = np.greater_equal(z, np.float32(MIN_RANGE_M), out=self._keep)  # 0 (no surface) fails
        keep &= np.less_equal(z, np.float32(MAX_RANGE_M), out=self._keep2)
        keep &= np.greater(disp, 0, out=self._keep2)
        keep &= np.greater_equal(words[n : 2 * n], self._drop_below, out=self._keep2)
        idx = np.flatnonzero(keep)
        z_meas = disp[idx]
        np.divide(self.fb, z_meas, out=z_meas)
        return idx, z_meas

    def _flying_pixels(self, z_true: DepthArray) -> DepthArray:
        """``z_true`` with some depth-edge pixels moved towards their farther neighbour (in
        disparity space, as a stereo matcher would); ``z_true`` itself when none moves."""
        if self.flying_prob <= 0:
            return z_true
        h, w = self.height, self.width
        img = z_true.reshape(h, w)
        pad, far, thr = self._pad, self._far, self._tmp
        pad[1:-1, 1:-1] = img
        np.maximum(pad[1:-1, :-2], pad[1:-1, 2:], out=far)  # left, right
        np.maximum(far, pad[:-2, 1:-1], out=far)  # up
        np.maximum(far, pad[2:, 1:-1], out=far)  # down
        far -= img  # the jump to the farthest neighbour
        np.multiply(img, np.float32(EDGE_JUMP_REL), out=thr)
        np.maximum(thr, np.float32(EDGE_JUMP_M), out=thr)
        edge = np.greater(far, thr, out=self._mask)
        edge &= np.greater(img, 0, out=self._mask2)
        cand = np.flatnonzero(edge)
        if len(cand) == 0:
            return z_true
        fly = cand[self.rng.random(len(cand)) < self.flying_prob]
        alpha = (MAX_FLYING_MIX * self.rng.random(len(fly))).astype(np.float32)
        near = z_true[fly]
        far_z = near + far.ravel()[fly]
        out = self._z
        out[:] = z_true
        out[fly] = 1.0 / ((1 - alpha) / near + alpha / far_z)
        return out

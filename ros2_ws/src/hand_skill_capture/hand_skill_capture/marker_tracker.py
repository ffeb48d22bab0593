"""Coloured markers in a registered RGB-D pair -> the 22 labelled 3-D points of seed 003.

Seed 003 (section 5) captures in two steps: "positions of markers were detected on color
image. Next, depth information and calibration parameters were used to obtain 3D
positions". Here:

1. colour: one hue per finger (tips and joints alike) and one for the wrist; a pixel is a
   marker pixel when it is saturated and bright and its hue is near a class hue (skin,
   wall and held objects are far less saturated); connected components are the blobs;
2. depth: the median of the valid depths inside the blob after dropping values far from
   it (holes, and the background bleeding in along the silhouette: the seed's "noise
   along boundaries between surfaces at different distance"), pushed back by 0.71 marker
   radii (the median depth of a sphere's visible cap) to the marker centre, back-projected
   through the (undistorted) pixel centroid;
3. labels: within a colour class, by the hand's geometry (order along the finger from the
   wrist, radial vs ulnar wrist point) or, once tracking, by a gated assignment to the
   predicted points (the skeleton's prediction, else the previous frame).

No middleware here; `capture_node` feeds images in and publishes what comes out.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from hand_description.marker_colours import MARKER_COLOURS

from . import skeleton as sk

CLASS_MARKERS: dict[str, tuple[str, ...]] = {
    **{f: sk.marker_chain(f) for f in sk.FINGERS}, "wrist": sk.WRIST_MARKERS}
_IDX = {m: i for i, m in enumerate(sk.MARKERS)}


def _hue_full(rgb: tuple[float, float, float]) -> float:
    """Hue on OpenCV's HSV_FULL scale (0..255) of a linear colour as rendered (sRGB-ish)."""
    srgb = [c ** (1 / 2.2) for c in rgb]
    return colorsys.rgb_to_hsv(*srgb)[0] * 256.0


@dataclass
class Blob:
    cls: str
    u: float  # centroid, px
    v: float
    area: int
    point: np.ndarray | None  # (3,) marker centre in the camera optical frame, m
    confidence: float


class MarkerDetector:
    """Colour blobs with robust 3-D positions.

    hue_tolerance on OpenCV's 0..255 hue scale; min_saturation / min_value 0..255; areas
    in px; marker_radius m; depth_window m: depths farther than this from the blob median
    are dropped; a blob over max_area_ratio x one ball's area is not a marker, one over
    merged_ratio x is two touching markers and split in two.
    """

    def __init__(self, colours: dict[str, tuple[float, float, float]] | None = None,
                 hue_tolerance: float = 14.0, min_saturation: int = 180, min_value: int = 150,
                 min_area: int = 4, max_area: int = 4000, marker_radius: float = 0.005,
                 depth_window: float = 0.012, max_area_ratio: float = 2.5,
                 merged_ratio: float = 1.6) -> None:
        self.colours = dict(colours or MARKER_COLOURS)
        self.hues = {c: _hue_full(rgb) for c, rgb in self.colours.items()}
        self.hue_tolerance = hue_tolerance
        self.min_saturation, self.min_value = min_saturation, min_value
        self.min_area, self.max_area = min_area, max_area
        self.marker_radius = marker_radius
        self.depth_window = depth_window
        self.max_area_ratio = max_area_ratio
        self.merged_ratio = merged_ratio

        # hue -> class index (-1: none), one table lookup per saturated pixel
        self._lut = np.full(256, -1, dtype=np.int16)
        hue = np.arange(256)
        for i, c in enumerate(self.colours):
            d = np.abs(((hue - self.hues[c] + 128) % 256) - 128)
            self._lut[d <= self.hue_tolerance] = i

    def class_map(self, rgb: np.ndarray) -> np.ndarray:
        """Per pixel: the index of its colour class in `self.colours`, or -1."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
        strong = cv2.inRange(hsv, (0, self.min_saturation, self.min_value), (255, 255, 255)) > 0
        out = np.full(strong.shape, -1, dtype=np.int16)
        out[strong] = self._lut[hsv[..., 0][strong]]
        return out

    def detect(self, rgb: np.ndarray, depth_m: np.ndarray, camera_matrix: np.ndarray,
               distortion: np.ndarray | None = None) -> list[Blob]:
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
        strong = cv2.inRange(hsv, (0, self.min_saturation, self.min_value), (255, 255, 255))
        ys, xs = np.nonzero(strong)
        cls = self._lut[hsv[ys, xs, 0]]
        k = np.asarray(camera_matrix, float)
        blobs = []
        for i, c in enumerate(self.colours):
            sel = cls == i
            if not sel.any():
                continue
            y0, x0 = ys[sel].min(), xs[sel].min()
            mask = np.zeros((ys[sel].max() - y0 + 1, xs[sel].max() - x0 + 1), np.uint8)
            mask[ys[sel] - y0, xs[sel] - x0] = 1
            n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
            for j in range(1, n):
                area = int(stats[j, cv2.CC_STAT_AREA])
                if not self.min_area <= area <= self.max_area:
                    continue
                x, y, w, h = (int(stats[j, q]) for q in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                          cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
                sub = labels[y:y + h, x:x + w] == j
                z = depth_m[y0 + y:y0 + y + h, x0 + x:x0 + x + w][sub]
                u, v = centroids[j][0] + x0, centroids[j][1] + y0
                point, conf = self._point(z, u, v, area, k, distortion)
                if point is not None:
                    # a marker is a small sphere: a blob much larger than one at its depth is
                    # something else of that colour (a held object, clothing)
                    expected = np.pi * (k[0, 0] * self.marker_radius / point[2]) ** 2
                    if area > self.max_area_ratio * expected:
                        continue
                    if area > self.merged_ratio * expected:
                        # two markers of one finger touching in the image (a curled
                        # fingertip against its DIP): split the blob in two
                        py, px = np.nonzero(sub)
                        blobs += self._split(c, px + x0 + x, py + y0 + y, depth_m, k,
                                             distortion)
                        continue
                blobs.append(Blob(c, float(u), float(v), area, point, conf))
        return blobs

    def _split(self, cls: str, xs: np.ndarray, ys: np.ndarray, depth_m: np.ndarray,
               k: np.ndarray, distortion: np.ndarray | None) -> list[Blob]:
        """Two blobs from the pixels of one (k-means on the pixel positions)."""
        pix = np.column_stack([xs, ys]).astype(np.float32)
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.1)
        _, labels, centres = cv2.kmeans(pix, 2, None, criteria, 2, cv2.KMEANS_PP_CENTERS)
        out = []
        for j in range(2):
            sel = labels.ravel() == j
            z = depth_m[ys[sel], xs[sel]]
            point, conf = self._point(z, float(centres[j][0]), float(centres[j][1]),
                                      int(sel.sum()), k, distortion)
            # a half blob's centroid sits off its ball's centre toward the cut
            out.append(Blob(cls, float(centres[j][0]), float(centres[j][1]), int(sel.sum()),
                            point, 0.7 * conf))
        return out

    def _point(self, z: np.ndarray, u: float, v: float, area: int, k: np.ndarray,
               distortion: np.ndarray | None) -> tuple[np.ndarray | None, float]:
        z = z[np.isfinite(z) & (z > 0)]
        if z.size < 3:
            return None, 0.0
        z = z[np.abs(z - np.median(z)) < self.depth_window]
        if z.size < 3:
            return None, 0.0
        zc = float(np.median(z)) + 0.71 * self.marker_radius
        if distortion is not None and np.any(distortion):
            xy = cv2.undistortPoints(np.array([[[u, v]]], float), k,
                                     np.asarray(distortion, float)).reshape(2)
        else:
            xy = np.array([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1]])
        return np.array([xy[0] * zc, xy[1] * zc, zc]), float(min(1.0, z.size / max(0.5 * area, 1.0)))


class MarkerLabeller:
    """Names the blobs: geometry when nothing is known, else the prediction, gated."""

    def __init__(self, gate: float = 0.025) -> None:
        self.gate = gate  # m: a blob farther than this from its predicted marker is not it
        self.previous: np.ndarray | None = None

    def label(self, blobs: list[Blob], predicted: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """-> points (22, 3) (NaN where unseen) and confidences (22,)."""
        points = np.full((sk.N_MARKERS, 3), np.nan)
        conf = np.zeros(sk.N_MARKERS)
        by_class: dict[str, list[Blob]] = {}
        for b in blobs:
            if b.point is not None and b.cls in CLASS_MARKERS:
                by_class.setdefault(b.cls, []).append(b)
        reference = predicted if predicted is not None else self.previous
        if reference is not None and np.isfinite(reference).all():
            for cls, bs in by_class.items():
                self._assign(cls, bs, reference, points, conf)
        else:
            self._by_geometry(by_class, points, conf)
        self.previous = np.where(np.isfinite(points), points,
                                 self.previous if self.previous is not None else np.nan)
        return points, conf

    def reset(self) -> None:
        self.previous = None

    def _assign(self, cls: str, bs: list[Blob], reference: np.ndarray, points: np.ndarray,
                conf: np.ndarray) -> None:
        idx = [_IDX[m] for m in CLASS_MARKERS[cls]]
        cost = np.linalg.norm(np.array([b.point for b in bs])[:, None, :] - reference[idx][None],
                              axis=2)
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols):
            if cost[r, c] <= self.gate:
                points[idx[c]] = bs[r].point
                conf[idx[c]] = bs[r].confidence

    def _by_geometry(self, by_class: dict[str, list[Blob]], points: np.ndarray,
                     conf: np.ndarray) -> None:
        """Only a complete, unambiguous view is labelled without a prediction."""
        wrist = by_class.get("wrist", [])
        if len(wrist) != 3:
            return
        w = np.array([b.point for b in wrist])
        centre = w.mean(axis=0)
        axis = np.linalg.svd(w - centre)[2][0]
        order = np.argsort((w - centre) @ axis)
        radial_ref = [b.point for c in ("index", "thumb") for b in by_class.get(c, [])]
        if not radial_ref:
            return
        ref = np.mean(radial_ref, axis=0)
        ends = w[order[[0, -1]]]
        if np.linalg.norm(ends[0] - ref) > np.linalg.norm(ends[1] - ref):
            order = order[::-1]  # order[0] is now the radial end
        for name, k in zip(sk.WRIST_MARKERS, order):
            points[_IDX[name]] = wrist[k].point
            conf[_IDX[name]] = wrist[k].confidence
        wc = points[_IDX["marker_wrist_center"]]
        for f in sk.FINGERS:
            bs = by_class.get(f, [])
            names = CLASS_MARKERS[f]
            if len(bs) != len(names):
                continue
            d = [np.linalg.norm(b.point - wc) for b in bs]
            for name, k in zip(names, np.argsort(d)):
                points[_IDX[name]] = bs[k].point
                conf[_IDX[name]] = bs[k].confidence

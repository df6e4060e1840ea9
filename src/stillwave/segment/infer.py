"""Progressive patch-based water segmentation of a high-resolution photo (paper §2).

A pyramid from the photo down to a longest edge of at most 512 px; 512x512 patches with
50% overlap at every level; the coarse probability is upsampled bilinearly to the next
level and only patches holding pixels whose probability changed by more than 0.2 between
the two previous levels are segmented again; the maximum is taken over levels and
overlapping patches; levels stop at 4K; a tiled guided filter (OpenCV contrib) upscales
the result to the photo's resolution. numpy in, numpy out.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from ..masks import is_water, water_fraction
from ..tiling import patch_origins
from .guided import guided_upscale, sharpen
from .settings import SegmentSettings

__all__ = [
    "SegmentResult", "NetPredictor", "onnx_bytes", "onnxruntime_available", "segment_water", "water_probability",
    "pyramid_sizes", "patch_origins", "guided_upscale", "sharpen", "confine_soft_edge", "drop_unsure_bodies",
]

#: A predictor maps a batch of patches (B, P, P, 3) uint8 sRGB to (B, P, P) float32 in [0, 1].
Predictor = Callable[[np.ndarray], np.ndarray]

@dataclass
class SegmentResult:
    """mask: (H, W) uint8 soft water mask at the photo's size (255 = water); `prob` is the
    same as float32 in [0, 1] (made on request: a 16000x9000 float map alone is 576 MB)."""

    mask: np.ndarray
    levels: list[tuple[int, int]] = field(default_factory=list)
    """(width, height) of each pyramid level, coarsest first"""
    patches: list[tuple[int, int]] = field(default_factory=list)
    """(segmented, total) patches per level"""
    seconds: float = 0.0

    @property
    def prob(self) -> np.ndarray:
        return self.mask.astype(np.float32) * (1.0 / 255.0)

    @property
    def water_fraction(self) -> float:
        return water_fraction(self.mask)


def _check_photo(photo: np.ndarray) -> None:
    if not isinstance(photo, np.ndarray) or photo.ndim != 3 or photo.shape[2] != 3 or photo.dtype != np.uint8:
        raise ValueError(f"photo must be an (H, W, 3) uint8 array, got {getattr(photo, 'shape', None)} {getattr(photo, 'dtype', None)}")


def pyramid_sizes(width: int, height: int, *, base: int = 512, max_edge: int = 4096) -> list[tuple[int, int]]:
    """(w, h) per level, coarsest first: the photo halved until its longest edge is at most
    `base`, keeping the levels whose longest edge is at most `max_edge`."""
    sizes = [(int(width), int(height))]
    while max(sizes[-1]) > base:
        w, h = sizes[-1]
        sizes.append((max(1, math.ceil(w / 2)), max(1, math.ceil(h / 2))))
    kept = [s for s in sizes if max(s) <= max_edge]
    return kept[::-1]


def _resize(img: np.ndarray, size: tuple[int, int], interp: int) -> np.ndarray:
    if (img.shape[1], img.shape[0]) == size:
        return img
    return cv2.resize(img, size, interpolation=interp)


def _crop_padded(img: np.ndarray, y: int, x: int, p: int) -> np.ndarray:
    """A p x p crop at (y, x), edge-replicated where the level is smaller than a patch."""
    c = img[y : y + p, x : x + p]
    if c.shape[0] < p or c.shape[1] < p:
        c = cv2.copyMakeBorder(np.ascontiguousarray(c), 0, p - c.shape[0], 0, p - c.shape[1], cv2.BORDER_REFLECT_101
                               if min(c.shape[:2]) > 1 else cv2.BORDER_REPLICATE)
    return c


def water_probability(
    photo: np.ndarray, predict: Predictor, *, settings: SegmentSettings = SegmentSettings(),
    progress: Callable[[str], None] | None = None,
) -> SegmentResult:
    """Run the progressive framework. photo: (H, W, 3) uint8 sRGB. -> SegmentResult."""
    _check_photo(photo)
    t0 = time.perf_counter()
    s = settings
    H, W = photo.shape[:2]
    sizes = pyramid_sizes(W, H, base=s.patch, max_edge=s.max_edge)
    stride = max(1, int(round(s.patch * (1 - s.overlap))))
    if s.upscale_small and max(H, W) < s.patch:
        # A photo smaller than a patch is shown to the network enlarged to the patch's size, not
        # mirrored into it: reflect-padded (a lake mirrored below its own shore) the network's
        # water came out unsure, 210-250 instead of 255, on a 320x200 photo; the guided filter
        # brings the probability back to the photo's size.
        k = s.patch / max(H, W)
        sizes = [(max(1, round(W * k)), max(1, round(H * k)))]
        finest = cv2.resize(photo, sizes[0], interpolation=cv2.INTER_CUBIC)
    else:
        finest = _resize(photo, sizes[-1], cv2.INTER_AREA)
    prev: np.ndarray | None = None  # probability at the previous level
    changed: np.ndarray | None = None  # pixels of the previous level that changed by > threshold
    counts = []
    for li, (lw, lh) in enumerate(sizes):
        # Each level from the finest kept one: one area-averaging pass per level.
        img = finest if li == len(sizes) - 1 else _resize(finest, (lw, lh), cv2.INTER_AREA)
        if prev is None:
            base = np.zeros((lh, lw), np.float32)
        else:
            base = _resize(prev, (lw, lh), cv2.INTER_LINEAR)
        ys, xs = patch_origins(lh, s.patch, stride), patch_origins(lw, s.patch, stride)
        grid = [(y, x) for y in ys for x in xs]
        if changed is None:
            todo = grid  # the first two levels have no earlier pair to compare: segment all
        else:
            ch = _resize(changed.astype(np.uint8), (lw, lh), cv2.INTER_NEAREST)
            # Integral image: does a patch hold any changed pixel?
            ii = np.pad(ch.astype(np.int32).cumsum(0).cumsum(1), ((1, 0), (1, 0)))
            todo = []
            for y, x in grid:
                y1, x1 = min(y + s.patch, lh), min(x + s.patch, lw)
                if ii[y1, x1] - ii[y, x1] - ii[y1, x] + ii[y, x] >= max(1, s.min_changed):
                    todo.append((y, x))
        new = base.copy()
        for b in range(0, len(todo), s.batch):
            chunk = todo[b : b + s.batch]
            batch = np.stack([_crop_padded(img, y, x, s.patch) for y, x in chunk])
            pred = np.asarray(predict(batch), dtype=np.float32)
            if pred.shape != (len(chunk), s.patch, s.patch):
                raise ValueError(f"predictor returned {pred.shape}, expected {(len(chunk), s.patch, s.patch)}")
            for (y, x), p in zip(chunk, pred):
                h, w = min(s.patch, lh - y), min(s.patch, lw - x)
                np.maximum(new[y : y + h, x : x + w], p[:h, :w], out=new[y : y + h, x : x + w])
        counts.append((len(todo), len(grid)))
        if progress:
            progress(f"level {li} ({lw}x{lh}): segmented {len(todo)} of {len(grid)} patches")
        # Pixels this level raised by more than the threshold (new >= base: a maximum).
        changed = None if prev is None else (new - base) > s.threshold
        prev = new
    mask = guided_upscale(prev, photo, radius=s.gf_radius, eps=s.gf_eps, tile=s.gf_tile, gain=s.gf_gain,
                          out_dtype=np.uint8)
    if s.drop_unsure:
        mask = drop_unsure_bodies(mask)
    if s.soft_band > 0:
        # the guided filter's radius in photo pixels (it is scaled with the upscale factor)
        r = s.gf_radius * max(1.0, max(H, W) / max(sizes[-1]))
        mask = confine_soft_edge(mask, s.soft_band * r)
    return SegmentResult(mask=mask, levels=sizes, patches=counts, seconds=time.perf_counter() - t0)


#: A separate water body (a component of the water, masks.is_water, other than the largest) is kept only when at
#: least a tenth of it reaches this value (its 90th percentile): the network was sure somewhere in it.
SURE_WATER = 230


def drop_unsure_bodies(mask: np.ndarray, sure: int = SURE_WATER, max_pixels: int = 1 << 24) -> np.ndarray:
    """The mask without its unsure separate water bodies: every component of the water but the
    largest whose 90th percentile is below ``sure`` is removed, with the soft halo around it (the
    pixels nearer to it than to any kept body). A pond the network is sure of stays a body of its
    own (tests/segment/test_water_bodies.py); a soft grey blob in a bright sky (the bundled
    example's, 90th percentile 214 against the lake's 255) goes.

    A mask of more than ``max_pixels`` (16 MP) is judged on a copy reduced by an integer factor
    (area average), each of its components' sureness read from its own full-resolution pixels, and
    the reduced verdict is scaled back up: the int32 labels and distances of a
    16000 x 9000 mask would take 1.2 GB, the copy's take 130 MB (tests/segment/test_infer.py's
    memory bound)."""
    import cv2

    H, W = mask.shape
    f = max(1, math.ceil(math.sqrt(H * W / max_pixels)))
    small = mask if f == 1 else cv2.resize(mask, (max(1, W // f), max(1, H // f)), interpolation=cv2.INTER_AREA)
    core = is_water(small).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=8)
    if n <= 2:
        return mask
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    drop = []
    for i in range(1, n):
        if i == largest:
            continue
        x, y, w, h = stats[i, :4]
        sel = lab[y : y + h, x : x + w] == i
        if f == 1:
            vals = mask[y : y + h, x : x + w][sel]
        else:  # the component's own full-resolution pixels: sureness is not averaged away
            box = mask[y * f : (y + h) * f, x * f : (x + w) * f]
            sel = np.repeat(np.repeat(sel, f, 0), f, 1)[: box.shape[0], : box.shape[1]]
            vals = box[sel & is_water(box)]
        if vals.size == 0 or np.percentile(vals, 90) < sure:
            drop.append(i)
    if not drop:
        return mask
    # each pixel's nearest body (a connected component of the cores, cv2's labels), then ours
    _, near = cv2.distanceTransformWithLabels(1 - core, cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_CCOMP)
    ours = np.zeros(int(near.max()) + 1, np.int32)
    ours[near[core > 0]] = lab[core > 0]
    gone = np.isin(ours[near], drop).astype(np.uint8)
    del near, lab
    if f > 1:
        gone = cv2.resize(gone, (W, H), interpolation=cv2.INTER_NEAREST)
    out = mask.copy()
    out[gone > 0] = 0
    return out


def confine_soft_edge(mask: np.ndarray, band: float, tile_rows: int = 512) -> np.ndarray:
    """``mask`` (uint8, modified in place and returned) with every soft value that is not water
    (masks.is_water) and lies farther than about ``band`` pixels from any water pixel set to 0.

    The guided filter gives the water a soft edge a few radii wide, which the renderer uses as
    the water layer's opacity. Farther out, a faint probability the network left in the sky or
    on land (the bundled example: up to 71/255, 100-180 px above its lake, no pixel of it water)
    would be drawn as a veil of water over the photo: the render showed it as a dark triangle in
    the sky where the texture's inpainting is dark. Water pixels (what every IoU counts)
    never change. The distance is measured on cells of ``f`` pixels (the band over 8):
    up to one cell more than ``band``. Memory: a few row tiles and the reduced grid."""
    import cv2

    H, W = mask.shape
    if band <= 0 or H == 0 or W == 0:
        return mask
    f = max(1, int(band // 8))
    hc, wc = -(-H // f), -(-W // f)
    cells = np.zeros((hc, wc), np.uint8)  # 1 where a cell holds a water pixel
    step = max(f, (tile_rows // f) * f)
    for y0 in range(0, H, step):
        blk = is_water(mask[y0 : y0 + step])
        h = blk.shape[0]
        pad = np.zeros((-(-h // f) * f, wc * f), bool)
        pad[:h, :W] = blk
        cells[y0 // f : y0 // f + pad.shape[0] // f] = pad.reshape(pad.shape[0] // f, f, wc, f).any(axis=(1, 3))
    if not cells.any():
        return mask  # no water at all: nothing to measure from (the caller decides what that means)
    rad = int(math.ceil(band / f)) + 1
    near = cv2.dilate(cells, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rad + 1, 2 * rad + 1))) > 0
    cols = np.arange(W) // f
    for y0 in range(0, H, step):
        rows = np.arange(y0, min(H, y0 + step)) // f
        far = ~near[rows][:, cols]
        blk = mask[y0 : y0 + step]
        blk[far & ~is_water(blk)] = 0
    return mask


class _OnnxInput:
    """Export wrapper: (B, P, P, 3) uint8 -> normalised NCHW -> the network's water logits,
    so the ONNX graph takes the patches as they are (no numpy transpose per batch)."""

    def __new__(cls, net):
        import torch

        class Wrapped(torch.nn.Module):
            def __init__(self, inner):
                super().__init__()
                self.inner = inner

            def forward(self, x):  # noqa: D102
                x = x.permute(0, 3, 1, 2).float()
                return self.inner((x - 128.0) * (1.0 / 128.0))

        return Wrapped(net)


def onnx_bytes(net, patch: tuple[int, int] = (512, 512), batch: int = 1) -> bytes:
    """Export `net` (a MosaicWaterNet) to an in-memory ONNX graph for `batch` patches of `patch`
    (h, w) pixels; input (batch, h, w, 3) uint8, output (batch, 1, h/4, w/4) float32 logits.
    All shapes are static, so the exporter folds the TF "SAME" padding arithmetic into
    constants and ONNX Runtime can fuse the pads into the convolutions (with a dynamic batch
    axis the pads stayed runtime Shape/Gather/Pad nodes: about 40% of the time, measured).
    Made from our own PyTorch model at run time (nothing is downloaded or cached on disk)."""
    import io
    import warnings

    import torch

    from .net import static_input_sizes

    x = torch.zeros((int(batch), int(patch[0]), int(patch[1]), 3), dtype=torch.uint8)
    buf = io.BytesIO()
    wrapped = _OnnxInput(net.eval())
    with warnings.catch_warnings(), torch.no_grad(), static_input_sizes(wrapped, x):
        warnings.simplefilter("ignore")
        torch.onnx.export(wrapped, (x,), buf, dynamo=False, input_names=["patches"],
                          output_names=["logits"], opset_version=17, do_constant_folding=True)
    return buf.getvalue()


def onnxruntime_available() -> bool:
    try:
        import onnx  # noqa: F401  (torch's exporter needs it)
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


class NetPredictor:
    """Wrap a water network as a Predictor: (B, P, P, 3) uint8 -> (B, P, P) float32 probability.

    The stride-4 logit is brought to the patch size with TF's legacy bilinear alignment
    (output pixel i samples logit i / 4), as the model was trained, then squashed.

    backend:
    - "onnxruntime" (the default where it is installed, "auto"): the network is exported
      from the PyTorch model once per patch size (in memory, about 2 s) and run by ONNX
      Runtime's CPU provider; about 4x less CPU per 512x512 patch than eager PyTorch (0.41 vs
      1.73 CPU-s per patch with 2 threads on a 2-core machine: bench/segment.py --backend-ratio),
      with the same
      probabilities up to float rounding (tests/segment/test_infer.py);
    - "torch": eager PyTorch in channels_last (about 20% less CPU than the default layout);
      ``jit=True`` traces and freezes it first (no gain per patch, so off by default).
    threads: intra-op threads (default: torch's setting, i.e. the machine's cores)."""

    def __init__(self, net, *, threads: int | None = None, jit: bool = False, backend: str = "auto"):
        import torch

        self.torch = torch
        if backend == "auto":
            backend = "onnxruntime" if onnxruntime_available() else "torch"
            if backend == "torch":
                warnings.warn("onnx or onnxruntime is not installed: segmenting with eager PyTorch, which takes several "
                              "times the CPU (pip install onnx onnxruntime)", RuntimeWarning, stacklevel=2)
        if backend not in ("onnxruntime", "torch"):
            raise ValueError(f"unknown backend {backend!r} (onnxruntime, torch, auto)")
        self.backend = backend
        self.threads = int(threads) if threads else torch.get_num_threads()
        # channels_last: about 20% less CPU per patch than the default layout.
        self.net = net.eval()
        if backend == "torch":
            self.net = self.net.to(memory_format=torch.channels_last)
        self._fast = None
        self._jit = jit
        self._sessions: dict[tuple[int, int], list] = {}
        self._pool = None
        if threads and backend == "torch":
            torch.set_num_threads(int(threads))

    def _module(self, x):
        torch = self.torch
        if self._fast is None and self._jit:
            try:
                import warnings

                with warnings.catch_warnings(), torch.inference_mode():
                    warnings.simplefilter("ignore")
                    self._fast = torch.jit.optimize_for_inference(torch.jit.trace(self.net, x[:1]))
            except Exception:  # pragma: no cover - an unusual torch build: stay eager
                self._jit = False
        return self._fast if self._fast is not None else self.net

    def _session(self, hw: tuple[int, int]):
        """One single-threaded ONNX Runtime session per worker thread for patches of size hw."""
        sess = self._sessions.get(hw)
        if sess is None:
            import onnxruntime as ort

            model = onnx_bytes(self.net, hw)
            sess = []
            for _ in range(self.threads):
                so = ort.SessionOptions()
                so.intra_op_num_threads = 1
                so.inter_op_num_threads = 1
                so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
                so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
                so.log_severity_level = 3
                sess.append(ort.InferenceSession(model, so, providers=["CPUExecutionProvider"]))
            self._sessions[hw] = sess
        return sess

    def _run_onnx(self, batch: np.ndarray) -> np.ndarray:
        # Patches are spread over single-threaded sessions, one worker thread each (ONNX
        # Runtime releases the GIL): measured here about 25% less CPU per patch than one
        # session with two intra-op threads, which synchronise inside every layer. Each patch
        # is computed by one thread alone, so the result does not depend on the scheduling.
        sessions = self._session(batch.shape[1:3])
        if len(sessions) == 1 or len(batch) == 1:
            return np.concatenate([sessions[0].run(None, {"patches": batch[i : i + 1]})[0][:, 0] for i in range(len(batch))])
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(len(sessions), thread_name_prefix="stillwave-segment")
        k = len(sessions)

        def work(j: int) -> list[tuple[int, np.ndarray]]:
            return [(i, sessions[j].run(None, {"patches": batch[i : i + 1]})[0][0, 0]) for i in range(j, len(batch), k)]

        out = [None] * len(batch)
        for part in self._pool.map(work, range(k)):
            for i, lg in part:
                out[i] = lg
        return np.stack(out)

    def logits(self, batch: np.ndarray) -> np.ndarray:
        """(B, P, P, 3) uint8 -> (B, P/4, P/4) float32 water logits."""
        batch = np.ascontiguousarray(batch, dtype=np.uint8)
        if self.backend == "onnxruntime":
            # One patch per call: a static batch of 1 wastes nothing on a level's last, partial
            # batch, and it costs no more CPU per patch than batches of 4 or 8.
            return self._run_onnx(batch)
        torch = self.torch
        x = torch.from_numpy(batch).permute(0, 3, 1, 2).float()
        x = ((x - 128.0) * (1.0 / 128.0)).contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            return self._module(x)(x)[:, 0].contiguous().numpy()

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        lg = self.logits(batch)
        P = batch.shape[1]
        out = np.empty((len(batch), P, batch.shape[2]), np.float32)
        fy, fx = lg.shape[1] / P, lg.shape[2] / batch.shape[2]
        M = np.array([[fx, 0, 0], [0, fy, 0]], np.float32)
        for i, l in enumerate(lg):
            up = cv2.warpAffine(np.ascontiguousarray(l), M, (batch.shape[2], P),
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
            out[i] = 1.0 / (1.0 + np.exp(-up))
        return out


def segment_water(photo: np.ndarray, *, net=None, settings: SegmentSettings = SegmentSettings(),
                  progress: Callable[[str], None] | None = None) -> SegmentResult:
    """Segment the water of an (H, W, 3) uint8 sRGB photo with the shipped model (or `net`)."""
    from .build import build_water

    _check_photo(photo)
    predict = NetPredictor(net if net is not None else build_water())
    return water_probability(photo, predict, settings=settings, progress=progress)

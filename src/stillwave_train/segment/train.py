"""Fine-tune the water head of MOSAIC R4 on synthetic composites and pseudo-labelled real photos
(paper supplemental, "Dataset for water segmentation"). Resumable.

    python -m stillwave_train.segment.train --arch mosaic --cache CACHE --minutes 50

Stages (each skips what CACHE already holds, so an interrupted run picks up where it was):
  1. pseudo-labels: the original model's confident water / not-water on every real photo;
  2. composites: N synthetic pairs rendered by stillwave.render (plus held-out ones for the bench);
  3. training: half the batches synthetic, half real (the paper trains the same number of
     iterations on each), checkpointing every few minutes; --minutes bounds this run's wall time;
  4. export: float16 safetensors into src/stillwave/weights with sha256, command and commit.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from stillwave.masks import is_water
from stillwave.provenance import git_commit

REPO = Path(__file__).resolve().parents[3]


def start_net(arch: str, tflite: Path):
    """The network a run starts from (and the teacher of its pseudo-labels): the water head on
    MOSAIC R4 ("mosaic", the TFLite file `tflite`, by default --mosaic's). "deeplab", the water
    head on the ADE20K DeepLab (a deeplabv3_mnv2_ade20k TFLite file), only marks the sky water
    of bench/segment.py's held-out composites (teacher_maps); nothing is trained from it."""
    if arch == "mosaic":
        from .mosaic_import import build_mosaic_water

        return build_mosaic_water(tflite)
    if arch == "deeplab":
        from .tflite_import import build_water_from_tflite

        return build_water_from_tflite(tflite)
    raise ValueError(f"unknown start network {arch!r}; choose mosaic or deeplab")


def backbone_of(net):
    """(stem, blocks) of the water network, for freezing the early layers."""
    return net.mosaic.stem, net.mosaic.blocks


def _log(msg: str) -> None:
    print(time.strftime("%H:%M:%S"), msg, flush=True)


def _save_npz(path: Path, **arrs) -> None:
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrs)
    os.replace(tmp, path)


# --- stage 1: pseudo-labels ------------------------------------------------------------------
def make_pseudo(cache: Path, tflite: Path, photos: list[Path], longest: int = 1024, arch: str = "mosaic") -> list[Path]:
    from .data import load_small, pseudo_label
    from stillwave.segment.infer import NetPredictor, water_probability
    from stillwave.segment.settings import SegmentSettings

    out_dir = cache / "pseudo"
    out_dir.mkdir(parents=True, exist_ok=True)
    teacher = None
    done = []
    for i, p in enumerate(photos):
        f = out_dir / f"{i:03d}_{p.stem[:40]}.npz"
        if not f.exists():
            if teacher is None:
                teacher = NetPredictor(start_net(arch, tflite))
            img = load_small(p, longest)
            prob = water_probability(img, teacher, settings=SegmentSettings(max_edge=longest)).prob
            lab = pseudo_label(prob)
            _save_npz(f, image=img, label=lab, source=str(p))
            _log(f"pseudo {p.name}: water {float((lab == 1).mean()):.3f} ignored {float((lab == 255).mean()):.3f}")
        done.append(f)
    return done


def teacher_maps(cache: Path, tflite: Path, photos: list[Path], longest: int = 768, arch: str = "mosaic") -> dict[str, np.ndarray]:
    """The original model's water probability (uint8, 255 = 1) on each photo as
    data.load_small(p, longest) loads it; cached. Composites use it to ignore a sky photo's
    own water instead of calling it dry."""
    from .data import load_small
    from stillwave.segment.infer import NetPredictor, water_probability
    from stillwave.segment.settings import SegmentSettings

    d = cache / (f"teacher{longest}" if arch == "deeplab" else f"teacher{longest}_{arch}")
    d.mkdir(parents=True, exist_ok=True)
    teacher, out = None, {}
    for p in photos:
        f = d / (hashlib.sha1(str(p).encode()).hexdigest()[:16] + ".npy")
        if not f.exists():
            if teacher is None:
                teacher = NetPredictor(start_net(arch, tflite))
            m = water_probability(load_small(p, longest), teacher, settings=SegmentSettings(max_edge=longest)).mask
            tmp = f.with_suffix(".tmp.npy")
            np.save(tmp, m)
            os.replace(tmp, f)
        out[str(p)] = np.load(f)
    return out


# --- stage 2: composites ---------------------------------------------------------------------
def make_composites(cache: Path, split: str, n: int, photos: list[Path], *, size: int, seed: int,
                    water: dict[str, np.ndarray], haze: float = 0.0, recolour: float = 0.0, posts: float = 0.0,
                    foreground: float = 0.0, calm: float = 0.0) -> list[Path]:
    from .data import load_small, make_composite

    out_dir = cache / f"synth_{split}"
    out_dir.mkdir(parents=True, exist_ok=True)
    skies = None
    files = []
    t0 = time.time()
    for i in range(n):
        f = out_dir / f"{i:05d}.npz"
        if not f.exists():
            if skies is None:
                skies = [load_small(p, 768) for p in photos]
            rng = np.random.default_rng([seed, i])
            k = int(rng.integers(len(skies)))
            j = int(rng.integers(len(skies)))
            obj = skies[j]
            # The foreground's texture (--foreground) only from what the teacher calls dry; the
            # plain and augmented composites of earlier runs are unchanged (foreground 0).
            obj_water = water[str(photos[j])] if foreground > 0 else None
            img, lab = make_composite(skies[k], rng, size, objects=obj, sky_water=water[str(photos[k])], haze=haze,
                                      objects_water=obj_water,
                                      recolour=recolour, posts=posts, foreground=foreground, calm=calm)
            _save_npz(f, image=img, label=lab)
            if i % 50 == 0:
                _log(f"composite {split} {i}/{n} ({time.time() - t0:.0f} s)")
        files.append(f)
    return files


def mine_composites(cache: Path, pools: list[tuple[list[Path], int]], photos: list[Path], predict, *, keep: int,
                    per_photo: float) -> list[Path]:
    """Hard-example mining: score candidate training composites with `predict` (an
    infer.Predictor, e.g. NetPredictor of the current weights; the full pipeline, as the
    bench scores) and keep the `keep` with the lowest IoU, at most a share
    `per_photo` of them from any one sky/shore photo (so one photo cannot fill the set).
    pools: (files, seed) of each make_composites call (the seed recovers each file's photo).
    Only training photos are involved; held-out composites are never looked at. The
    selection (file, photo, IoU) is written to CACHE/mined.json; cached like the rest."""
    from stillwave.segment.infer import water_probability

    rec_f = cache / "mined.json"
    if rec_f.exists():
        rec = json.loads(rec_f.read_text())
        return [Path(r["file"]) for r in rec["kept"]]
    scored = []
    t0 = time.time()
    for files, seed in pools:
        for i, f in enumerate(files):
            k = int(np.random.default_rng([seed, i]).integers(len(photos)))  # as make_composites drew it
            z = np.load(f)
            lab = z["label"]
            m = is_water(water_probability(z["image"], predict).mask)
            valid = lab != 255
            g = (lab == 1) & valid
            u = int((m & valid | g).sum())
            iou = float((m & g).sum() / u) if u else 1.0
            scored.append((iou, str(f), str(photos[k])))
        _log(f"mined {len(scored)} candidates ({time.time() - t0:.0f} s)")
    scored.sort()
    cap = max(1, int(per_photo * keep))
    kept, per = [], {}
    for iou, f, ph in scored:
        if len(kept) >= keep:
            break
        if per.get(ph, 0) < cap:
            kept.append({"file": f, "photo": ph, "iou": iou})
            per[ph] = per.get(ph, 0) + 1
    rec = {"candidates": len(scored), "kept": kept, "candidate_mean_iou": float(np.mean([s[0] for s in scored])),
           "kept_mean_iou": float(np.mean([r["iou"] for r in kept])), "per_photo": per}
    rec_f.write_text(json.dumps(rec, indent=1) + "\n")
    _log(f"kept {len(kept)} of {len(scored)} (IoU {rec['kept_mean_iou']:.3f}; all {rec['candidate_mean_iou']:.3f})")
    return [Path(r["file"]) for r in kept]


# --- stage 3: training -----------------------------------------------------------------------
class Sampler:
    """Random crops with flips and mild colour jitter from cached (image, label) pairs."""

    def __init__(self, files: list[Path], crop: int, rng: np.random.Generator, *, scale=(0.5, 1.0)):
        self.items = []
        for f in files:
            z = np.load(f)
            self.items.append((z["image"], z["label"]))
        self.crop, self.rng, self.scale = crop, rng, scale

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        img, lab = self.items[int(self.rng.integers(len(self.items)))]
        h, w = lab.shape
        c = self.crop
        s = self.rng.uniform(*self.scale) * min(h, w)
        s = max(min(s, min(h, w)), 16)
        y, x = int(self.rng.uniform(0, h - s + 1)), int(self.rng.uniform(0, w - s + 1))
        im = cv2.resize(img[y : y + int(s), x : x + int(s)], (c, c), interpolation=cv2.INTER_AREA)
        lb = cv2.resize(lab[y : y + int(s), x : x + int(s)], (c, c), interpolation=cv2.INTER_NEAREST)
        if self.rng.random() < 0.5:
            im, lb = im[:, ::-1], lb[:, ::-1]
        im = im.astype(np.float32) * self.rng.uniform(0.8, 1.2, 3).astype(np.float32) + np.float32(self.rng.uniform(-15, 15))
        return np.clip(im, 0, 255).astype(np.float32), lb

    def batch(self, n: int):
        import torch

        ims, lbs = zip(*(self.sample() for _ in range(n)))
        x = torch.from_numpy(np.stack(ims)).permute(0, 3, 1, 2).sub(128.0).div(128.0).contiguous()
        y = torch.from_numpy(np.stack(lbs).astype(np.int64))
        return x, y


def _loss(net, x, y):
    import torch
    import torch.nn.functional as F

    from stillwave.segment.net import tf_resize_bilinear

    logit = tf_resize_bilinear(net(x), x.shape[-2:])[:, 0]
    valid = y != 255
    if not bool(valid.any()):
        return logit.sum() * 0.0
    return F.binary_cross_entropy_with_logits(logit[valid], y[valid].float())


def train(cache: Path, tflite: Path, real: list[Path], synth: list[Path], *, minutes: float, max_steps: int,
          batch: int, crop: int, lr: float, freeze_blocks: int, seed: int, restart: bool = False,
          snapshots: bool = False, arch: str = "mosaic", l2sp: float = 0.0) -> Path:
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(seed)
    ckpt = cache / "checkpoint.pt"
    net = start_net(arch, tflite)
    # L2-SP (Li et al. 2018): a pull towards the starting weights, so a fine-tune keeps what
    # the original network knew (weight l2sp on the sum of squared differences).
    start = {k: v.detach().clone() for k, v in net.named_parameters()} if l2sp > 0 else None
    # The early, high-resolution layers are kept as ADE20K trained them (cheaper, less overfitting).
    stem, blocks = backbone_of(net)
    frozen = [stem, *blocks[:freeze_blocks]]
    for m in frozen:
        for p in m.parameters():
            p.requires_grad_(False)
    params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=1e-4)
    step, rng_state, st = 0, None, {}
    if ckpt.exists():
        st = torch.load(ckpt, weights_only=False)  # our own file, written below
        net.load_state_dict(st["net"])
        if "opt" in st:  # not in a checkpoint made from exported weights (--init-from FILE.safetensors)
            opt.load_state_dict(st["opt"])
        step, rng_state = st["step"], st["rng"]
        _log(f"resumed from {ckpt} at step {step}")
    # --restart: a new cosine cycle from the resumed step to max_steps (a warm restart of a
    # finished run); the start is kept in the checkpoint, so resuming a restarted run continues it.
    cycle0 = st.get("cycle0", 0)
    if restart and step > 0 and st.get("cycle_end") != max_steps:
        cycle0 = step
        _log(f"warm restart: cosine from step {step} to {max_steps}")
    rng = np.random.default_rng(seed)
    if rng_state is not None:
        rng.bit_generator.state = rng_state
    s_real = Sampler(real, crop, rng, scale=(0.35, 1.0))
    s_syn = Sampler(synth, crop, rng, scale=(0.6, 1.0))
    net.train()
    t_end = time.time() + minutes * 60
    t_save = time.time()
    losses = []
    log_f = open(cache / "train_log.jsonl", "a")

    def save():
        tmp = ckpt.with_suffix(".tmp")
        torch.save({"net": net.state_dict(), "opt": opt.state_dict(), "step": step, "rng": rng.bit_generator.state,
                    "cycle0": cycle0, "cycle_end": max_steps}, tmp)
        os.replace(tmp, ckpt)
        if snapshots:
            (cache / "snapshots").mkdir(exist_ok=True)
            shutil.copyfile(ckpt, cache / "snapshots" / f"step{step:05d}.pt")

    while step < max_steps and time.time() < t_end:
        # Cosine decay over max_steps, so a resumed or longer run continues the same schedule.
        for g in opt.param_groups:
            u = min((step - cycle0) / max(1, max_steps - cycle0), 1.0)
            g["lr"] = lr * (0.1 + 0.9 * 0.5 * (1 + np.cos(np.pi * u)))
        src = s_syn if step % 2 == 0 else s_real
        x, y = src.batch(batch)
        loss = _loss(net, x, y)
        if start is not None:
            loss = loss + l2sp * sum(((p - start[k]) ** 2).sum() for k, p in net.named_parameters() if p.requires_grad)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        step += 1
        if step % 10 == 0:
            rec = {"step": step, "loss": float(np.mean(losses[-10:])), "lr": opt.param_groups[0]["lr"], "time": time.time()}
            log_f.write(json.dumps(rec) + "\n")
            log_f.flush()
            _log(f"step {step} loss {rec['loss']:.4f}")
        if time.time() - t_save > 240:
            save()
            t_save = time.time()
    save()
    _log(f"stopped at step {step} ({'max steps' if step >= max_steps else 'time budget'}); checkpoint {ckpt}")
    return ckpt


def _blend(sd: dict, other: dict, w: float) -> dict:
    """(1 - w) * sd + w * other for the floating-point tensors of two state dicts of one
    network (float32); the others (BatchNorm counters) are sd's."""
    return {k: ((1.0 - w) * v.float() + w * other[k].float()) if v.is_floating_point() else v for k, v in sd.items()}


def _init_checkpoint(ckpt: Path, src: Path, average: Path | None, w: float) -> None:
    """A new run's starting checkpoint: `src` (weights, step, optimiser state and schedule),
    its weights optionally averaged with `average`'s (weight w), e.g. the shipped "soup"."""
    import torch

    if src.suffix == ".safetensors":
        # Exported weights (e.g. the shipped segment_water.safetensors, float16): the weights
        # only, as float32; the step from its .json record (so --restart starts the new cosine
        # cycle there); no optimiser state (AdamW starts afresh) and no sampler state.
        from stillwave.segment.build import load_water_state

        side = src.with_suffix(".json")
        steps = int(json.loads(side.read_text()).get("steps", 0)) if side.is_file() else 0
        st = {"net": {k: v.float() if v.is_floating_point() else v for k, v in load_water_state(src).items()},
              "step": steps, "rng": None}
    else:
        st = torch.load(src, weights_only=False)
    if average is not None:
        other = torch.load(average, weights_only=False)["net"]
        st["net"] = _blend(st["net"], other, w)
    st["init"] = {"from": str(src), "average": str(average) if average else None, "average_weight": w if average else None}
    torch.save(st, ckpt)
    _log(f"initialised {ckpt} from {src}" + (f" averaged with {average} (weight {w})" if average else ""))


# --- stage 4: export -------------------------------------------------------------------------
ARCH_RECORD = {
    "mosaic": {"architecture": "stillwave.segment.mosaic.MosaicWaterNet (MOSAIC R4 multi-kernel pyramid, OS16, water head over ADE20K-top31 classes 22, 27)",
               "origin": "fine-tuned from mosaic_r4_ade20k31_uint8.tflite (mlcommons/mobile_open R4, MLCommons Association License = Apache-2.0 text); see segment_NOTICE"},
}
#: The code whose changes make a provenance record "modified since commit".
CODE_PATHS = ("src/stillwave/segment", "src/stillwave_train/segment")


def export(cache: Path, out: Path, argv: list[str], info: dict) -> str:
    import torch

    from stillwave.segment.build import save_water_weights, water_net_for

    st = torch.load(cache / "checkpoint.pt", weights_only=False)
    net = water_net_for(st["net"], "checkpoint")
    avg = info.pop("average", None)
    start_w = info.pop("average_start", None)
    swa_from = info.pop("swa_from", None)
    if swa_from is not None:
        # Stochastic weight averaging: the uniform mean of the run's snapshots (one per
        # checkpoint save, --snapshots) from step swa_from on, the final checkpoint included.
        snaps = {}
        for f in sorted((cache / "snapshots").glob("step*.pt")):
            s = torch.load(f, weights_only=False)
            if s["step"] >= swa_from:
                snaps[int(s["step"])] = s["net"]
        snaps[int(st["step"])] = st["net"]
        if len(snaps) < 2:
            raise SystemExit(f"--swa-from {swa_from}: fewer than two snapshots in {cache / 'snapshots'}")
        w = 1.0 / len(snaps)
        nets = [snaps[k] for k in sorted(snaps)]
        sd = {k: sum(w * n[k].float() for n in nets) if v.is_floating_point() else v for k, v in st["net"].items()}
        net.load_state_dict(sd)
        info["swa"] = {"steps": sorted(snaps), "snapshots": str(cache / "snapshots")}
    elif avg:
        # Weight averaging (a "model soup" / WiSE-FT) of this run's checkpoint with another
        # checkpoint of the same network, e.g. the one this run resumed from.
        path, w = avg
        other = torch.load(path, weights_only=False)
        net.load_state_dict(_blend(st["net"], other["net"], w))
        info["averaged_with"] = {"checkpoint": str(path), "checkpoint_steps": int(other["step"]), "its_weight": w}
    elif start_w:
        # WiSE-FT against the run's own start (the imported network): (1 - w) * fine-tuned + w * start.
        tflite, w = start_w
        net.load_state_dict(_blend(st["net"], start_net(info["arch"], tflite).state_dict(), w))
        info["averaged_with_start"] = {"model": str(tflite), "its_weight": w}
    else:
        net.load_state_dict(st["net"])
    sha = save_water_weights(net, out)
    commit, dirty = info.pop("commit", None) or git_commit(*CODE_PATHS, cwd=REPO)
    rec = {
        "file": out.name,
        "sha256": sha,
        "bytes": out.stat().st_size,
        "dtype": "float16",
        **(ARCH_RECORD[info.get("arch", "mosaic")]),
        "command": "python -m stillwave_train.segment.train " + " ".join(argv),
        "git_commit": commit,
        "code_modified_since_commit": dirty,
        "steps": int(st["step"]),
        **info,
    }
    (out.with_suffix(".json")).write_text(json.dumps(rec, indent=2) + "\n", encoding="utf-8")
    _log(f"exported {out} ({rec['bytes']} bytes, sha256 {sha})")
    return sha


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="python -m stillwave_train.segment.train", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", type=Path, required=True, help="folder for pseudo-labels, composites and the checkpoint")
    ap.add_argument("--arch", choices=["mosaic"], default="mosaic",
                    help="the network to fine-tune: MOSAIC R4 (--mosaic); its own water head is the pseudo-label teacher")
    ap.add_argument("--mosaic", type=Path, default=None, help="the MOSAIC R4 model (default shared/models/mosaic_r4_ade20k31_uint8.tflite)")
    ap.add_argument("--l2sp", type=float, default=0.0, help="training: weight of the pull towards the starting weights (L2-SP; 0: none)")
    ap.add_argument("--average-start", type=float, default=0.0,
                    help="export: average the weights with the run's starting network, this its weight (WiSE-FT; 0: none)")
    ap.add_argument("--photos", type=Path, default=REPO / ".." / "shared" / "photos", help="folder of real photos")
    ap.add_argument("--minutes", type=float, default=50.0, help="wall-time budget of the training stage in this run")
    ap.add_argument("--max-steps", type=int, default=3000, help="length of the learning-rate schedule")
    ap.add_argument("--synthetic", type=int, default=600, help="number of training composites")
    ap.add_argument("--heldout", type=int, default=60, help="number of held-out composites (for the bench)")
    ap.add_argument("--size", type=int, default=384, help="composite side in pixels")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--crop", type=int, default=320)
    ap.add_argument("--lr", type=float, default=2e-4)
    ap.add_argument("--freeze-blocks", type=int, default=4, help="backbone blocks kept frozen (after the stem)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--augmented", type=int, default=0,
                    help="extra training composites with hazy / recoloured dry land (data.augment_dry)")
    ap.add_argument("--haze", type=float, default=0.6, help="share of the --augmented composites with haze")
    ap.add_argument("--recolour", type=float, default=0.4, help="share of the --augmented composites recoloured")
    ap.add_argument("--posts", type=float, default=0.0, help="share of the --augmented composites with reeds and posts in the water")
    ap.add_argument("--foreground-n", type=int, default=0,
                    help="more training composites (new seeds, --haze/--recolour/--posts as the augmented ones) of "
                         "which a share --foreground has dry ground in front of the water (a beach, bank or pier)")
    ap.add_argument("--foreground", type=float, default=0.5,
                    help="share of the --foreground-n composites with dry ground in front of the water")
    ap.add_argument("--calm", type=float, default=0.0,
                    help="share of the --foreground-n composites with still water (wind 1.5-3.5 m/s, little chop: "
                         "a near-exact mirror of the shore)")
    ap.add_argument("--mine", type=int, default=0,
                    help="hard-example mining: N candidate composites (half plain, half with --haze, new seeds), scored by --mine-weights")
    ap.add_argument("--mine-keep", type=int, default=300, help="mining: how many of the hardest candidates to train on")
    ap.add_argument("--mine-per-photo", type=float, default=0.15, help="mining: largest share of the kept ones from one photo")
    ap.add_argument("--mine-repeat", type=int, default=2, help="mining: extra copies of each kept composite in the synthetic pool (all candidates are in it once)")
    ap.add_argument("--mine-weights", type=Path, default=None,
                    help="mining: safetensors file of the network that scores the candidates (default: the shipped weights)")
    ap.add_argument("--init-from", type=Path, default=None,
                    help="a new CACHE with no checkpoint starts from this checkpoint file (its step and optimiser state), "
                         "or from exported .safetensors weights (the step from their .json; a fresh optimiser)")
    ap.add_argument("--init-average", type=Path, default=None,
                    help="with --init-from: start from the average of its weights and this checkpoint's (--init-average-weight)")
    ap.add_argument("--init-average-weight", type=float, default=0.5, help="with --init-average: that checkpoint's weight")
    ap.add_argument("--restart", action="store_true",
                    help="resuming a checkpoint: start a new cosine cycle from its step to --max-steps")
    ap.add_argument("--average-with", type=Path, default=None,
                    help="export: average the weights with this checkpoint file (e.g. the one the run resumed from)")
    ap.add_argument("--average-weight", type=float, default=0.5, help="export: the --average-with checkpoint's weight")
    ap.add_argument("--snapshots", action="store_true",
                    help="training: keep a copy of every checkpoint save in CACHE/snapshots (for --swa-from)")
    ap.add_argument("--swa-from", type=int, default=None,
                    help="export: the uniform mean of the snapshots from this step on and the final checkpoint")
    ap.add_argument("--stage", choices=["all", "pseudo", "data", "train", "export"], default="all")
    ap.add_argument("--out", type=Path, default=REPO / "src" / "stillwave" / "weights" / "segment_water.safetensors")
    a = ap.parse_args(argv)
    from .mosaic_import import DEFAULT_MOSAIC

    a.tflite = a.mosaic or DEFAULT_MOSAIC

    from .data import registry_photos, shared_photos

    a.cache.mkdir(parents=True, exist_ok=True)
    start_commit = git_commit(*CODE_PATHS, cwd=REPO)  # the code this run starts from is what trained the weights
    shared = shared_photos(a.photos)
    reg = registry_photos()
    # Sky/shore sources: held-out composites use photos no training composite uses.
    pool = shared + reg
    held_all = pool[::7]
    train_src = [p for p in pool if p not in held_all]
    held_src, syn_src = held_all, train_src
    if a.stage == "pseudo":
        make_pseudo(a.cache, a.tflite, train_src, arch=a.arch)
        return 0
    if a.stage in ("all", "data", "train"):
        real = make_pseudo(a.cache, a.tflite, train_src, arch=a.arch)
        water = teacher_maps(a.cache, a.tflite, pool, arch=a.arch)
        synth = make_composites(a.cache, "train", a.synthetic, syn_src, size=a.size, seed=a.seed, water=water)
        make_composites(a.cache, "heldout", a.heldout, held_src, size=a.size, seed=a.seed + 1000, water=water)
        if a.augmented:
            synth += make_composites(a.cache, f"augmented_h{a.haze:g}_r{a.recolour:g}" + (f"_p{a.posts:g}" if a.posts else ""),
                                     a.augmented, syn_src, size=a.size, seed=a.seed + 2000,
                                     water=water, haze=a.haze, recolour=a.recolour, posts=a.posts)
        if a.foreground_n:
            # "_dry": the foreground textures are filtered by the teacher's map (after run f1, whose
            # cache folder has no suffix and pasted water as dry ground).
            synth += make_composites(a.cache, f"foreground{a.foreground:g}_c{a.calm:g}_h{a.haze:g}_r{a.recolour:g}_p{a.posts:g}_dry",
                                     a.foreground_n, syn_src, size=a.size, seed=a.seed + 5000, water=water, haze=a.haze,
                                     recolour=a.recolour, posts=a.posts, foreground=a.foreground, calm=a.calm)
        if a.mine:
            from stillwave.segment.build import build_water
            from stillwave.segment.infer import NetPredictor

            half = a.mine // 2
            pools = [(make_composites(a.cache, "mine_plain", half, syn_src, size=a.size, seed=a.seed + 3000, water=water), a.seed + 3000),
                     (make_composites(a.cache, f"mine_h{a.haze:g}", a.mine - half, syn_src, size=a.size, seed=a.seed + 4000,
                                      water=water, haze=a.haze), a.seed + 4000)]
            mined = mine_composites(a.cache, pools, syn_src, NetPredictor(build_water(a.mine_weights), threads=1), keep=a.mine_keep,
                                    per_photo=a.mine_per_photo)
            # All candidates are new training data; the hardest count 1 + --mine-repeat times.
            synth += [f for files, _ in pools for f in files] + mined * a.mine_repeat
    if a.init_from is not None and not (a.cache / "checkpoint.pt").exists() and a.stage in ("all", "train"):
        _init_checkpoint(a.cache / "checkpoint.pt", a.init_from, a.init_average, a.init_average_weight)
    if a.stage in ("all", "train"):
        train(a.cache, a.tflite, real, synth, minutes=a.minutes, max_steps=a.max_steps, batch=a.batch, crop=a.crop,
              lr=a.lr, freeze_blocks=a.freeze_blocks, seed=a.seed, restart=a.restart, snapshots=a.snapshots,
              arch=a.arch, l2sp=a.l2sp)
    if a.stage in ("all", "export", "train"):
        export(a.cache, a.out, argv, {"real_photos": len(train_src), "composite_sky_photos": len(syn_src),
                                      "heldout_sky_photos": [str(p) for p in held_src], "synthetic": a.synthetic,
                                      "augmented": a.augmented, "haze": a.haze, "recolour": a.recolour, "posts": a.posts,
                                      **({"foreground": {"composites": a.foreground_n, "share": a.foreground, "calm": a.calm,
                                                         "seed": a.seed + 5000}} if a.foreground_n else {}),
                                      "crop": a.crop,
                                      "batch": a.batch, "lr": a.lr, "freeze_blocks": a.freeze_blocks,
                                      "threads": 1, "commit": start_commit, "arch": a.arch, "l2sp": a.l2sp,
                                      "average_start": (a.tflite, a.average_start) if a.average_start else None,
                                      **({"mined": {"candidates": a.mine, "kept": a.mine_keep, "per_photo": a.mine_per_photo,
                                                    "repeat": a.mine_repeat, "scored_by": str(a.mine_weights or "shipped weights"),
                                                    "seeds": [a.seed + 3000, a.seed + 4000]}} if a.mine else {}),
                                      **({"init_from": {"checkpoint": str(a.init_from), "averaged_with": str(a.init_average)
                                                        if a.init_average else None,
                                                        "its_weight": a.init_average_weight if a.init_average else None}}
                                         if a.init_from else {}),
                                      "average": (a.average_with, a.average_weight) if a.average_with else None,
                                      "swa_from": a.swa_from})
    return 0


if __name__ == "__main__":
    sys.exit(main())

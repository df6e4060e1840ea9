"""Training the reflection network on the synthetic pairs (paper §3, "Loss evaluation").

Masked L1 with λ = 0.1 outside the water; the mask multiplies the input. Runs on the CPU,
resumable: every ``--ckpt-every`` steps (and on stopping) the state goes to RUN/ckpt.pt, and
running the same command again continues where it stopped. The schedule (warm-up, cosine
decay) ends after ``--steps`` or ``--budget-minutes`` of training time, whichever comes first;
``--max-minutes`` bounds one invocation's wall time. It trains on random crops of the 224×224 pairs (the network is fully
convolutional; crops cost less per step on 2 cores) and evaluates on whole held-out pairs.

The shipped weights are the colour-normalised network (``--norm-ref 0.3``; the command that
trained them is in their JSON):

    python -m stillwave_train.reflect.train --data data/reflect --run runs/reflect \\
        --steps 20000 --batch 8 --crop 128 --lr 1e-3 --norm-ref 0.3 --target-gain 1.5 \\
        --export src/stillwave/weights/reflect_unet_colour.safetensors
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from stillwave.provenance import git_label
from stillwave.reflect.build import build_net, save_weights
from stillwave.reflect.net import LAMBDA_NON_WATER, NORM_REF, NetConfig, ReflectionUNet, masked_l1, normalise_pair

from .dataset import PATCH, list_shards, load_components, load_shard, random_colors, random_mask, shade_components_np

__all__ = ["DataPool", "train", "evaluate", "evaluate_gain", "predict_pairs", "heldout_masks", "water_l1", "l1_gain", "main"]


class DataPool:
    """All pairs of the finished shards of one split, held in memory; :meth:`refresh` picks up
    shards that a generator running in the background has written since."""

    def __init__(self, root: str | Path, split: str) -> None:
        self.root, self.split = Path(root), split
        self.seen: set[str] = set()
        self.inputs: list[np.ndarray] = []
        self.targets: list[np.ndarray] = []
        self.sources: list[str] = []
        self.tcomp: list[np.ndarray | None] = []
        self.aux: list[np.ndarray | None] = []

    def refresh(self) -> int:
        for p in list_shards(self.root, self.split):
            if p.name in self.seen:
                continue
            try:
                x, y, meta = load_shard(p)
            except (OSError, ValueError, KeyError):
                continue  # a shard being replaced; next time
            try:
                comps = load_components(p)
            except (OSError, ValueError, KeyError):
                continue
            self.seen.add(p.name)
            self.inputs.extend(x)
            self.targets.extend(y)
            self.tcomp.extend(comps[0] if comps is not None else [None] * len(x))
            self.aux.extend(comps[1] if comps is not None else [None] * len(x))
            self.sources.extend(m.get("source", "") for m in meta)
        return len(self.inputs)

    def __len__(self) -> int:
        return len(self.inputs)

    def batch(
        self, rng: np.random.Generator, n: int, crop: int, norm_ref: float = 0.0, target_gain: float = 0.0
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(masked input, target, mask) tensors (n, 3|1, crop, crop): random pairs, random crops,
        horizontal flips and random masks.

        With ``norm_ref`` > 0 (the colour-normalised network): pairs that kept the renderer's
        components are shaded again with new random water and sky colours (random_colors)
        and quantised to 8 bits like a photo; the pair is normalised (net.normalise_pair) and
        both sides are multiplied by one random gain (log-normal, σ 0.3 overall and 0.08 per
        channel), so the network follows the input's brightness instead of fixing its own."""
        xs, ys, ms = [], [], []
        for _ in range(n):
            i = int(rng.integers(0, len(self.inputs)))
            x, y = self.inputs[i], self.targets[i]
            oy, ox = (int(v) for v in rng.integers(0, PATCH - crop + 1, 2))
            sl = (slice(oy, oy + crop), slice(ox, ox + crop))
            if norm_ref > 0 and self.tcomp[i] is not None:
                oc, sh = random_colors(rng)
                x = np.rint(shade_components_np(self.tcomp[i][sl], self.aux[i][sl], oc, sh) * 255.0).astype(np.uint8)
            else:
                x = x[sl]
            y = y[sl]
            if rng.random() < 0.5:
                x, y = x[:, ::-1], y[:, ::-1]
            xs.append(x)
            ys.append(y)
            ms.append(random_mask(rng, crop))
        if norm_ref <= 0:
            return _to_tensors(np.stack(xs), np.stack(ys), np.stack(ms))
        m = np.stack(ms)
        xn, yn, _ = normalise_pair(np.stack(xs).astype(np.float32) / 255.0, np.stack(ys).astype(np.float32) / 255.0, m, norm_ref, target_gain)
        k = np.exp(rng.normal(0.0, 0.3, (n, 1, 1, 1)) + rng.normal(0.0, 0.08, (n, 1, 1, 3))).astype(np.float32)
        return _nhwc(xn * k), _nhwc(yn * k), torch.from_numpy(np.ascontiguousarray(m, np.float32))[:, None]


def _to_tensors(x8: np.ndarray, y8: np.ndarray, m: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    m_t = torch.from_numpy(np.ascontiguousarray(m, np.float32))[:, None]
    x = torch.from_numpy(np.ascontiguousarray(x8)).permute(0, 3, 1, 2).float().div_(255.0) * m_t
    y = torch.from_numpy(np.ascontiguousarray(y8)).permute(0, 3, 1, 2).float().div_(255.0)
    return x, y, m_t


def _nhwc(a: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(a, np.float32)).permute(0, 3, 1, 2).contiguous()


def heldout_masks(n: int, seed: int = 1234) -> np.ndarray:
    """(n, 224, 224) float32: the fixed masks the held-out evaluation uses."""
    rng = np.random.default_rng(seed)
    return np.stack([random_mask(rng, PATCH) for _ in range(n)])


def water_l1(pred: np.ndarray, target: np.ndarray, mask: np.ndarray) -> float:
    """Mean |pred − target| over water pixels (mask ≥ 0.5) and channels; arrays in [0, 1],
    pred/target (N, H, W, 3), mask (N, H, W)."""
    w = mask >= 0.5
    return float(np.abs(pred - target)[w].mean())


def l1_gain(pred: np.ndarray, target: np.ndarray, mask: np.ndarray) -> float:
    """Mean over pairs of the water-pixel L1 after each pair's best per-channel gain (least
    squares), the gain-fitted result clipped to [0, 1]: ../shared/tools/realism_judge.py's
    ``l1_gain``, which a texture's overall brightness and colour cast do not change (the fit's
    water colour absorbs them)."""
    out = []
    for p, t, m in zip(pred, target, mask):
        w = m >= 0.5
        x, r = p[w].astype(np.float64), t[w].astype(np.float64)
        g = (x * r).sum(0) / np.maximum((x * x).sum(0), 1e-9)
        out.append(np.abs(np.clip(x * g, 0, 1) - r).mean())
    return float(np.mean(out))


@torch.no_grad()
def predict_pairs(net: ReflectionUNet, inputs: np.ndarray, masks: np.ndarray, batch: int = 8) -> np.ndarray:
    """(N, H, W, 3) float textures of whole pairs (uint8 inputs, float masks), in [0, 1] for
    the plain network and, for the colour-normalised one, in the input's colours (undone,
    unbounded above)."""
    was = net.training
    net.eval()
    ref = float(getattr(net.cfg, "norm_ref", 0.0))
    preds = []
    for i in range(0, len(inputs), batch):
        x8, m = inputs[i : i + batch], masks[i : i + batch]
        if ref > 0:
            x = x8.astype(np.float32) / 255.0
            xn, _, mx = normalise_pair(x, x, m, ref)
            y = net(_nhwc(xn)).clamp_(min=0).permute(0, 2, 3, 1).numpy()
            preds.append(y * (mx / ref)[:, None, None, :])
        else:
            x, _, _ = _to_tensors(x8, x8, m)
            preds.append(net(x).clamp_(0, 1).permute(0, 2, 3, 1).numpy())
    net.train(was)
    return np.concatenate(preds)


def evaluate(net: ReflectionUNet, inputs: np.ndarray, targets: np.ndarray, masks: np.ndarray, batch: int = 8) -> float:
    """Held-out water-pixel L1 of the network on whole 224×224 pairs (uint8 inputs/targets)."""
    return water_l1(np.clip(predict_pairs(net, inputs, masks, batch), 0, 1), targets.astype(np.float32) / 255.0, masks)


def evaluate_gain(net: ReflectionUNet, inputs: np.ndarray, targets: np.ndarray, masks: np.ndarray, batch: int = 8) -> float:
    """Held-out :func:`l1_gain` of the network on whole pairs."""
    return l1_gain(predict_pairs(net, inputs, masks, batch), targets.astype(np.float32) / 255.0, masks)


def progress(step: int, steps: int, elapsed_s: float, budget_minutes: float) -> float:
    """How far the schedule is, in [0, 1]: by steps or by training time, whichever is further,
    so a run always finishes its learning-rate decay within its time budget."""
    p = step / max(1, steps)
    if budget_minutes > 0:
        p = max(p, elapsed_s / (budget_minutes * 60.0))
    return min(1.0, p)


def _lr_at(step: int, p: float, lr: float, warmup: int = 50) -> float:
    """Linear warm-up over ``warmup`` steps, then cosine decay to 5% over the schedule."""
    w = min(1.0, (step + 1) / warmup)
    return lr * w * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * p)))


#: Repository root (src/stillwave_train/reflect/train.py -> repo).
REPO_ROOT = Path(__file__).resolve().parents[3]
#: The code whose changes mark a provenance record's commit "+dirty(...)".
CODE_PATHS = ("src/stillwave/reflect", "src/stillwave_train/reflect")


def plot_curve(log_path: Path, out_png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(l) for l in log_path.read_text().splitlines() if l.strip()]
    tr = [r for r in rows if "loss" in r]
    ev = [r for r in rows if "heldout_l1" in r]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    if tr:
        s = np.array([r["step"] for r in tr])
        l = np.array([r["loss"] for r in tr])
        k = max(1, len(l) // 50)
        sm = np.convolve(l, np.ones(k) / k, mode="valid")
        ax.plot(s, l, color="0.8", lw=0.6, label="training loss (masked L1, λ=0.1)")
        ax.plot(s[k - 1 :], sm, color="C0", lw=1.5, label=f"training loss, mean of {k}")
    if ev:
        ax.plot([r["step"] for r in ev], [r["heldout_l1"] for r in ev], "o-", color="C3", label="held-out L1 on water")
        if any("heldout_l1_gain" in r for r in ev):
            eg = [r for r in ev if "heldout_l1_gain" in r]
            ax.plot([r["step"] for r in eg], [r["heldout_l1_gain"] for r in eg], "s-", color="C4", label="held-out L1 after best per-channel gain")
        for key, c in (("l1_identity", "C2"), ("l1_blur", "C1")):
            if key in ev[-1]:
                ax.axhline(ev[-1][key], color=c, ls="--", lw=1, label=f"held-out {key[3:]} baseline")
    ax.set_xlabel("step")
    ax.set_ylabel("L1 (values in [0, 1])")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("reflection network training")
    fig.tight_layout()
    fig.savefig(out_png)
    plt.close(fig)


def train(args: argparse.Namespace) -> dict:
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    run = Path(args.run)
    run.mkdir(parents=True, exist_ok=True)
    ckpt_p, log_p = run / "ckpt.pt", run / "log.jsonl"
    net = build_net(NetConfig(c1=args.c1, c2=args.c2, c3=args.c3, c4=args.c4, norm_ref=args.norm_ref))
    if args.init and not ckpt_p.is_file():  # fine-tune: start from other weights (same widths)
        from stillwave.reflect.build import load_net

        init = load_net(args.init)
        net.load_state_dict(init.state_dict())
        print(f"initialised from {args.init}", flush=True)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    step, elapsed, samples = 0, 0.0, 0
    rng = np.random.default_rng(args.seed)
    if ckpt_p.is_file():
        ck = torch.load(ckpt_p, weights_only=True)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        step, elapsed, samples = int(ck["step"]), float(ck["elapsed"]), int(ck["samples"])
        rng = np.random.default_rng([args.seed, step])  # a resumed run draws fresh, reproducible batches
        print(f"resumed from {ckpt_p} at step {step} ({elapsed / 60:.1f} min trained)", flush=True)
    pool = DataPool(args.data, "train")
    held = DataPool(args.data, "heldout")
    t_wait = time.time()
    while pool.refresh() < args.min_pairs:
        if time.time() - t_wait > args.wait_minutes * 60:
            raise SystemExit(f"only {len(pool)} training pairs in {args.data} after {args.wait_minutes} min")
        time.sleep(20)
    held.refresh()
    n_eval = min(args.eval_pairs, len(held))
    ev_x = np.stack(held.inputs[:n_eval]) if n_eval else None
    ev_y = np.stack(held.targets[:n_eval]) if n_eval else None
    ev_m = heldout_masks(n_eval) if n_eval else None

    def save_ckpt() -> None:
        tmp = ckpt_p.with_suffix(".tmp")
        torch.save({"model": net.state_dict(), "opt": opt.state_dict(), "step": step, "elapsed": elapsed, "samples": samples}, tmp)
        os.replace(tmp, ckpt_p)

    t_start = time.time()
    net.train()
    last = time.time()
    with open(log_p, "a") as log:
        while progress(step, args.steps, elapsed, args.budget_minutes) < 1.0:
            if time.time() - t_start > args.max_minutes * 60:
                print(f"stopping after {args.max_minutes} min this run; rerun the same command to continue", flush=True)
                break
            if step % 100 == 0:
                pool.refresh()
            for g in opt.param_groups:
                g["lr"] = _lr_at(step, progress(step, args.steps, elapsed, args.budget_minutes), args.lr)
            x, y, m = pool.batch(rng, args.batch, args.crop, args.norm_ref, args.target_gain)
            pred = net(x)
            loss = masked_l1(pred, y, m, LAMBDA_NON_WATER)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            now = time.time()
            elapsed += now - last
            last = now
            step += 1
            samples += args.batch
            row = {"step": step, "loss": round(loss.item(), 6), "lr": round(opt.param_groups[0]["lr"], 7), "elapsed_s": round(elapsed, 1), "pairs": len(pool)}
            log.write(json.dumps(row) + "\n")
            done = progress(step, args.steps, elapsed, args.budget_minutes) >= 1.0
            if step % args.eval_every == 0 or done:
                if n_eval:
                    e = {"step": step, "heldout_l1": round(evaluate(net, ev_x, ev_y, ev_m), 6), "elapsed_s": round(elapsed, 1)}
                    e["heldout_l1_gain"] = round(evaluate_gain(net, ev_x, ev_y, ev_m), 6)
                    log.write(json.dumps(e) + "\n")
                    print(
                        f"step {step}: loss {loss.item():.4f}, held-out L1 {e['heldout_l1']:.4f}, l1_gain {e['heldout_l1_gain']:.4f}, "
                        f"{elapsed / 60:.1f} min, {len(pool)} pairs", flush=True,
                    )
                last = time.time()  # evaluation time is not training time
            if step % args.ckpt_every == 0:
                save_ckpt()
                log.flush()
    save_ckpt()
    plot_curve(log_p, run / "curve.png")
    result = {"step": step, "steps": args.steps, "finished": progress(step, args.steps, elapsed, args.budget_minutes) >= 1.0, "train_minutes": round(elapsed / 60, 1), "samples": samples, "train_pairs": len(pool), "heldout_pairs": len(held)}
    if args.export:
        out = Path(args.export)
        heldout = evaluate(net, ev_x, ev_y, ev_m) if n_eval else None
        heldout_gain = evaluate_gain(net, ev_x, ev_y, ev_m) if n_eval else None
        prov = {
            "command": "python -m stillwave_train.reflect.train " + " ".join(shlex.quote(a) for a in args.argv),
            "commit": git_label(*CODE_PATHS, cwd=REPO_ROOT),
            "trained": {**result, "batch": args.batch, "crop": args.crop, "lr": args.lr, "loss": f"masked L1, lambda={LAMBDA_NON_WATER}", "norm_ref": args.norm_ref, "target_gain": args.target_gain, "init": str(args.init) if args.init else None},
            "dataset": {"root": str(args.data), "train_pairs": len(pool), "heldout_pairs": len(held), "train_sources": len(set(pool.sources)), "heldout_sources": len(set(held.sources))},
            "heldout_l1_first_pairs": {"n": n_eval, "l1": heldout, "l1_gain": heldout_gain},
            "torch": torch.__version__,
        }
        meta = save_weights(net.eval(), out, prov)
        shutil.copyfile(run / "curve.png", out.with_name(out.stem + "_training.png"))
        print(f"wrote {out} ({meta['size_bytes'] / 1e6:.2f} MB, sha256 {meta['sha256'][:12]}…)", flush=True)
    return result


def build_argparser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m stillwave_train.reflect.train", description="Train the reflection network (resumable).")
    ap.add_argument("--data", type=Path, required=True, help="dataset folder written by stillwave_train.reflect.dataset")
    ap.add_argument("--run", type=Path, required=True, help="run folder: checkpoint, log.jsonl, curve.png")
    ap.add_argument("--steps", type=int, default=3000, help="total optimiser steps (the schedule's length)")
    ap.add_argument("--batch", type=int, default=12)
    ap.add_argument("--crop", type=int, default=128, help="training crop side (multiple of 8, at most 224)")
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (the machine's cores are shared)")
    ap.add_argument(
        "--budget-minutes", type=float, default=120.0,
        help="total training time across resumes; the schedule ends at --steps or at this budget, whichever comes first (0 = no time limit)",
    )
    ap.add_argument("--max-minutes", type=float, default=1e9, help="stop this invocation after this many wall minutes (checkpointed; rerun to continue)")
    ap.add_argument("--eval-every", type=int, default=250)
    ap.add_argument("--eval-pairs", type=int, default=48)
    ap.add_argument("--ckpt-every", type=int, default=100)
    ap.add_argument("--min-pairs", type=int, default=256, help="wait until the dataset holds this many training pairs")
    ap.add_argument("--wait-minutes", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--c1", type=int, default=NetConfig.c1)
    ap.add_argument("--c2", type=int, default=NetConfig.c2)
    ap.add_argument("--c3", type=int, default=NetConfig.c3)
    ap.add_argument("--c4", type=int, default=NetConfig.c4)
    ap.add_argument(
        "--norm-ref", type=float, default=0.0,
        help=f"> 0: train the colour-normalised network (input water mean per channel = this; {NORM_REF} for the shipped weights) "
        "on pairs shaded again with realistic water colours; 0: the plain sRGB network",
    )
    ap.add_argument(
        "--target-gain", type=float, default=0.0,
        help="colour-normalised network: > 0 sets the target's water mean to norm_ref times this constant (structure only); "
        "0: the target keeps its brightness ratio to the input (net.normalise_pair)",
    )
    ap.add_argument("--init", type=Path, default=None, help="start from these weights (same widths) instead of a random initialisation")
    ap.add_argument("--export", type=Path, default=None, help="write the weights (safetensors + provenance JSON) here when stopping")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_argparser().parse_args(argv)
    if args.crop % 8 or not 8 <= args.crop <= PATCH:
        raise SystemExit("--crop must be a multiple of 8 in [8, 224]")
    if args.export is not None and not Path(args.export).parent.is_dir():
        # checked before training, not after it (a 55-minute run once ended in this error)
        raise SystemExit(f"--export: the folder {Path(args.export).parent} does not exist")
    args.argv = argv
    print(json.dumps(train(args)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Training and inference speed of the CNN on 2 cores.

Trains the traversability CNN (``travlib.classify.training_config("cnn")`` of the chosen profile:
Adam unless told otherwise, the balanced view, validation by terrain) on the profile's ``training``
dataset and, after every epoch, scores its AUC on the balanced view of the profile's
synthetic ``evaluation`` dataset. It reports the wall time from the start of training until
that AUC is within ``--tolerance`` (0.005) of the target: by default the synthetic-evaluation
AUC recorded in the shipped model's card. Then it measures inference: patches per second of
``model.predict_proba`` on float32 batches of 4096 patches. ``torch.set_num_threads(--threads)``.

Usage::

    TRAVLIB_PROFILE=paper python benchmarks/train_speed.py --json benchmarks/results/train_speed.json
    python benchmarks/train_speed.py --tiny --json /tmp/train_speed_tiny.json   # proves it runs

``--tiny`` uses the smoke profile's datasets, 2 epochs of 2,000 samples and the target of the
epochs themselves (it checks the script, not the speed). Dataset simulation (if the datasets
are not cached) is not timed. The training time includes the final calibration (temperature and
bias on the natural mix of the validation split, :mod:`travlib.classify._calibration`); the AUC
the target is judged on does not depend on it (the per-epoch AUC is the network's raw margin).
Timings on a shared machine are noisy; the JSON says how many cores were visible and the load
average at the start.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target-auc", type=float, default=None,
                    help="AUC to reach (default: the shipped model card's synthetic-evaluation AUC)")
    ap.add_argument("--tolerance", type=float, default=0.005)
    ap.add_argument("--max-epochs", type=int, default=None, help="default: the profile's cnn_epochs")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--tiny", action="store_true", help="a tiny configuration that proves the script works")
    ap.add_argument("--json", metavar="PATH", default=None, help="write the results here")
    args = ap.parse_args(argv)

    import torch

    from travlib.classify import (
        auc,
        make_model,
        make_split,
        predict_dataset,
        resolve_dataset,
        shipped_model,
        training_config,
    )
    from travlib.profiles import current_profile, get_profile

    profile = get_profile("smoke") if args.tiny else current_profile()
    train = resolve_dataset("training", progress=True, profile=profile)
    evaluation = resolve_dataset("evaluation", progress=True, profile=profile)
    cfg = training_config("cnn", profile, threads=args.threads)
    if args.max_epochs:
        cfg = replace(cfg, max_epochs=args.max_epochs)
    if args.tiny:
        cfg = replace(cfg, max_epochs=2, samples_per_epoch=2000)
    target = args.target_auc
    shipped = None
    if target is None and not args.tiny:
        shipped = shipped_model("cnn")
        target = shipped.card.get("metrics", {}).get("evaluation", {}).get("evaluation", {}).get("auc")
        if target is None:
            ap.error("the shipped model's card has no synthetic-evaluation AUC; give --target-auc")

    idx = evaluation.balanced_indices(0)
    x_eval = np.asarray(evaluation.patches[idx], dtype=np.float32)
    y_eval = evaluation.labels[idx]
    t0 = time.perf_counter()
    curve = []
    reached = {}

    def on_epoch(epoch, net, row):
        with torch.inference_mode():
            z = torch.cat([net(torch.from_numpy(x_eval[a:a + 4096])[:, None])
                           for a in range(0, len(x_eval), 4096)])
        a = auc(y_eval, (z[:, 1] - z[:, 0]).double().numpy())
        wall = time.perf_counter() - t0
        curve.append({"epoch": epoch, "wall_s": round(wall, 2), "eval_auc": a, "val_auc": row.get("val_auc")})
        print(f"epoch {epoch}: {wall:.0f} s, synthetic-evaluation AUC {a:.4f}", file=sys.stderr)
        if target is not None and a is not None and a >= target - args.tolerance and not reached:
            reached.update(epoch=epoch, wall_s=round(wall, 2), auc=a)
            return True
        return False

    split = make_split([train], cfg.split)
    model = make_model("cnn", cfg).fit(split, progress=True, on_epoch=on_epoch)
    train_wall = time.perf_counter() - t0
    if args.tiny and curve:
        target = max(c["eval_auc"] for c in curve if c["eval_auc"] is not None)

    threads = torch.get_num_threads()
    torch.set_num_threads(args.threads)
    try:
        n = min(len(x_eval), 20_000)
        model.predict_proba(x_eval[:min(n, 4096)])  # warm-up
        t = time.perf_counter()
        predict_dataset(model, evaluation, idx[:n])
        inference = n / (time.perf_counter() - t)
    finally:
        torch.set_num_threads(threads)

    out = {"profile": profile.name, "tiny": args.tiny, "threads": args.threads, "cpu_count": os.cpu_count(),
           "load_average_at_start": os.getloadavg(), "train_samples": len(split.train),
           "eval_samples": int(len(idx)), "target_auc": target, "tolerance": args.tolerance,
           "reached": reached or None, "train_wall_s": round(train_wall, 2), "epochs": curve,
           "inference_patches_per_s": round(inference, 1),
           "samples_per_s_by_epoch": [h.get("samples_per_s") for h in model.card["history"]],
           "calibration": {k: (model.card["calibration"] or {}).get(k)
                           for k in ("mode", "temperature", "bias", "validation", "ece")},
           "config": model.card["config"], "shipped_model_provisional": None if shipped is None
           else shipped.card.get("provisional")}
    print(json.dumps(out, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

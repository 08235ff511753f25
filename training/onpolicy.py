"""The last stage of a PSSN trained on its own lists: on-policy labels, then a fine-tune on them.

The dataset's positives are the valid sets the data generator found (the heuristics' sets, the hand's proposals
and sweeps); every other set of a training list counts as a negative. The network's own first sets are seldom
among those: the shipped 3-finger network's first set is valid for the oracle on 70-80 % of allegro-3f's test
cases and within 5 mm of a stored positive on none (docs/RESULTS.md "PSSN accuracy", the label columns). So
ListNet pushes its valid picks down with its invalid ones, and nothing tells the last stage which of the sets it
ranks first the hand can take.

Here the network itself ranks training-split clouds (:func:`label`): its first ``top`` last-stage sets on each
(instance, hand) are checked by the oracle (``validate``, the labels' own definition) and stored. Then the last
stage alone is trained (:func:`finetune`), earlier stages frozen: per sample a ListNet over those sets, the
oracle's verdicts as targets, and ``negatives`` sets drawn afresh from the rest of its list as targets 0 (so that
the sets nobody checked do not rise above the checked ones). Stages 1 .. N-1 do not change, so their lists are
computed once per sample and only the last stage's scorer runs per step. The grown 4- and 5-finger networks
(training/grow.py) are trained the same way (configs onpolicy-4, onpolicy-5): their last stage starts as a copy of
stage 3 with zero weights for the added member, and here it can learn to use that member.

    unigrasp train onpolicy --config onpolicy-3 --set init=runs/recovered/pssn-3.pt

writes ``out/labels/*.npz`` (resumable: a sample already labelled is skipped), ``out/last.pt``,
``out/average.pt`` (the weights averaged over the last ``average_last`` steps: the file to export),
``out/curves.png`` and ``out/metrics.json``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import torch

from training.config import OnPolicyConfig, config_dict
from training.loop import Checkpoint, WeightAverage, load_checkpoint, plot_curves, record, resume
from training.models.config import PSSNConfig
from training.models.layers import gather
from training.models.pssn import PSSN, extension_sets, inner_geometry, set_geometry
from unigrasp.inference.network_io import MASKED_BELOW, network_inputs

KIND = "pssn"


def instances(cfg: OnPolicyConfig) -> list[tuple[str, int, str]]:
    """(object id, scale index, hand name) of every sample: ``objects`` training-split objects drawn with
    ``object_seed``, at each of ``scales``, with every hand of ``hands`` and one of the ``procedural`` procedural
    grippers of the network's finger count (rotating)."""
    from unigrasp.clouds.objects.split import load_split

    train = load_split("train")
    rng = np.random.default_rng(cfg.object_seed)
    objects = [train[i] for i in sorted(rng.permutation(len(train))[:cfg.objects])]
    grippers = procedural_grippers(cfg.procedural, cfg.n_fingers, cfg.procedural_stream)
    out = []
    for j, oid in enumerate(objects):
        for s in cfg.scales:
            out += [(oid, s, h) for h in cfg.hands]
            if grippers:
                out.append((oid, s, grippers[(len(cfg.scales) * j + s) % len(grippers)]))
    return out


def procedural_grippers(count: int, n_fingers: int, stream: int = 0) -> list[str]:
    """The first ``count`` procedural grippers of ``stream`` with ``n_fingers`` fingers (dataset names)."""
    from training.data.hands import procedural_fingers, procedural_names

    if count <= 0:
        return []
    found = (p for p in procedural_names(50 * count, stream) if procedural_fingers(p) == n_fingers)
    return list(islice(found, count))  # draws specs only until ``count`` are found


def sample_path(cfg: OnPolicyConfig, oid: str, scale: int, hand: str) -> Path:
    return Path(cfg.out) / "labels" / f"{oid}@{scale}_{hand}.npz"


_worker: dict[str, Any] = {}


def _label_one(args: tuple[dict[str, Any], tuple[str, int, str]]) -> tuple[str, str | None]:
    """Label one sample in a worker: the network's first ``top`` last-stage sets and their oracle verdicts."""
    conf, (oid, scale, hand_name) = args
    cfg = OnPolicyConfig(**conf)
    path = sample_path(cfg, oid, scale, hand_name)
    if path.is_file():
        return str(path), None
    torch.set_num_threads(1)
    from training.data.generate import TABLE
    from training.data.hands import load_dataset_hand
    from training.train_pssn import hand_features
    from unigrasp.clouds.objects.instances import object_instance
    from unigrasp.clouds.objects.pose import ObjectDefectError
    from unigrasp.grasp.oracle import Cloud, validate

    if "model" not in _worker:
        _worker["model"] = load_model(cfg.init)
        _worker["feature"] = hand_features(cfg.autoencoder)
    model: PSSN = _worker["model"]
    try:
        rendered = object_instance(oid, scale).cloud()
    except ObjectDefectError as e:
        return str(path), str(e)
    # stored as float32: the oracle checks the points the file keeps
    points, normals = (np.asarray(a, dtype=np.float32).astype(np.float64) for a in (rendered.points, rendered.normals))
    feature = _worker["feature"](hand_name)
    sets = ranked_sets(model, points, normals, feature)[: cfg.top]
    hand = load_dataset_hand(hand_name)
    valid = (validate(hand, Cloud(points, normals), sets, support_plane=TABLE, seed=0).valid if len(sets)
             else np.zeros(0, dtype=bool))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez_compressed(tmp, points=points.astype(np.float32), normals=normals.astype(np.float32), feature=feature,
                        sets=sets, valid=valid, hand=hand_name)
    tmp.replace(path)
    return str(path), None


def load_model(path: str | Path) -> PSSN:
    return model_of(load_checkpoint(path, KIND))


def model_of(ck: Checkpoint) -> PSSN:
    """A checkpoint's network, in eval mode (no layer of it behaves otherwise in training)."""
    model = PSSN(PSSNConfig(**ck.config["model"])).eval()
    model.load_state_dict(ck.model)
    return model


def model_inputs(model: PSSN, points: np.ndarray, normals: np.ndarray, feature: np.ndarray
                 ) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor, torch.Tensor | None]:
    from model_export.graphs import model_args

    cfg = model.cfg
    return model_args(network_inputs(points.astype(np.float32), feature, cfg.encoder.npoints,
                                     normals.astype(np.float32) if cfg.normals_input else None))


def ranked_sets(model: PSSN, points: np.ndarray, normals: np.ndarray, feature: np.ndarray) -> np.ndarray:
    """(K, N) the last stage's sets that passed the masks, best first (as the service's graph ranks them)."""
    pts, centres, hand, nrm = model_inputs(model, points, normals, feature)
    with torch.no_grad():
        out = model(pts, centres, hand, normals=nrm)
    sets, scores = out["sets"][0].numpy(), out["scores"][0].numpy()
    return sets[scores > MASKED_BELOW].astype(np.int64)


def label(cfg: OnPolicyConfig, progress: bool = True) -> dict[str, Any]:
    """Label every sample of :func:`instances` not labelled yet, ``workers`` at a time."""
    from tqdm import tqdm

    todo = [t for t in instances(cfg) if not sample_path(cfg, *t).is_file()]
    skipped: list[str] = []
    t0 = time.perf_counter()
    conf = config_dict(cfg)
    jobs = [(conf, t) for t in todo]
    with tqdm(total=len(todo), desc=f"{cfg.name} labels", disable=not progress) as bar:
        if cfg.workers > 1 and len(jobs) > 1:
            with get_context("spawn").Pool(cfg.workers) as pool:
                for _, err in pool.imap_unordered(_label_one, jobs):
                    if err:
                        skipped.append(err)
                    bar.update(1)
        else:
            for job in jobs:
                _, err = _label_one(job)
                if err:
                    skipped.append(err)
                bar.update(1)
    return {"labelled": len(todo) - len(skipped), "skipped": skipped, "seconds": time.perf_counter() - t0}


@dataclass
class Sample:
    """One labelled sample with the frozen stages' output: the last stage's inputs (batch of one) and which
    entries of its flat (K, K1) list the checked sets are."""

    F1: torch.Tensor  # (1, K1, C) stage-1 points' features
    P1: torch.Tensor  # (1, K1, 3)
    N1: torch.Tensor  # (1, K1, 3) the normals the masks see
    prev: torch.Tensor  # (1, K, N - 1) the kept sets, positions in S1
    hand: torch.Tensor  # (1, 768)
    ok: torch.Tensor  # (K K1,) the entries that passed the masks
    pos: torch.Tensor  # (M,) flat entries of the checked sets
    y: torch.Tensor  # (M,) their verdicts, 0 / 1
    name: str


def prepare(model: PSSN, path: Path) -> tuple[Sample | None, torch.Tensor | None]:
    """A labelled file as a :class:`Sample` (None where its checked sets are all valid or all not: no ranking to
    learn), with the last stage's logits as the whole model computes them (for a check)."""
    d = np.load(path)
    valid = d["valid"].astype(bool)
    if not valid.any() or valid.all():
        return None, None
    n = model.cfg.n_fingers
    pts, centres, hand, nrm = model_inputs(model, d["points"], d["normals"], d["feature"])
    with torch.no_grad():
        out = model(pts, centres, hand, normals=nrm)
    s1, prev = out["s1"], out[f"prev{n}"]
    logits = out[f"logits{n}"].reshape(-1)
    ok = logits > MASKED_BELOW
    L = pts.shape[1]
    grid = extension_sets(s1, prev)[0].reshape(-1, n).sort(-1).values
    keys = _keys(grid, L)
    keys = torch.where(ok, keys, torch.full_like(keys, -1))
    checked = _keys(torch.from_numpy(np.sort(d["sets"], axis=1)), L)
    order = torch.argsort(keys)
    at = torch.searchsorted(keys[order], checked).clamp_max(len(keys) - 1)
    found = keys[order][at] == checked
    pos = order[at][found]
    y = torch.from_numpy(valid)[found].float()
    if len(pos) < 2 or not bool(y.any()) or bool(y.all()):
        return None, None
    sample = Sample(out["F1"], out["P1"], out["N1"], prev, hand, ok, pos, y, str(d["hand"]))
    return sample, logits


def _keys(sets: torch.Tensor, L: int) -> torch.Tensor:
    """(M, n) sorted cloud indices -> (M,) one int64 per set."""
    key = torch.zeros(len(sets), dtype=torch.int64)
    for j in range(sets.shape[1]):  # n columns, not candidates
        key = key * L + sets[:, j]
    return key


def last_stage_logits(model: PSSN, batch: list[Sample]) -> torch.Tensor:
    """(B, K K1) the last stage's logits of the samples, unmasked (as ``PSSN.forward`` computes them before its
    masks)."""
    stage = model.stages[-1]
    F1, P1, N1 = (torch.cat([getattr(s, k) for s in batch]) for k in ("F1", "P1", "N1"))
    prev, hand = torch.cat([s.prev for s in batch]), torch.cat([s.hand for s in batch])
    B, K = prev.shape[:2]
    f_set = gather(F1, prev).reshape(B, K, -1)
    p_set, n_set = gather(P1, prev), gather(N1, prev)
    geo = set_geometry(p_set, n_set, P1, N1) if model.cfg.set_geometry else None
    inner = inner_geometry(p_set, n_set) if stage.sees_shape else None
    return stage(f_set, F1, geo, hand, inner).reshape(B, -1)


def onpolicy_loss(logits: torch.Tensor, batch: list[Sample], negatives: int,
                  generator: torch.Generator | None = None) -> torch.Tensor:
    """Mean over the batch of ListNet over each sample's checked sets (targets their verdicts) and ``negatives``
    of its other unmasked entries drawn at random (targets 0)."""
    total = logits.new_zeros(())
    for b, s in enumerate(batch):  # B samples, not candidates
        rest = torch.nonzero(s.ok).squeeze(1)
        rest = rest[~torch.isin(rest, s.pos)]
        drawn = rest[torch.randperm(len(rest), generator=generator)[:negatives]]
        z = torch.cat([logits[b, s.pos], logits[b, drawn]])
        y = torch.cat([s.y, s.y.new_zeros(len(drawn))])
        total = total - (y / y.sum() * torch.log_softmax(z, 0)).sum()
    return total / len(batch)


def load_samples(model: PSSN, cfg: OnPolicyConfig, progress: bool = True) -> Iterator[Sample]:
    from tqdm import tqdm

    files = sorted((Path(cfg.out) / "labels").glob("*.npz"))
    for f in tqdm(files, desc=f"{cfg.name} lists", disable=not progress):
        s, _ = prepare(model, f)
        if s is not None:
            yield s


def finetune(cfg: OnPolicyConfig, progress: bool = True) -> dict[str, Any]:
    """Train the last stage of ``cfg.init`` on the labelled samples (resumes ``out/last.pt``)."""
    from tqdm import tqdm

    out = Path(cfg.out)
    torch.manual_seed(cfg.seed)
    ck = load_checkpoint(cfg.init, KIND)
    model = model_of(ck)
    if model.cfg.n_fingers != cfg.n_fingers:
        raise ValueError(f"{cfg.init} is a {model.cfg.n_fingers}-finger network, the config's is {cfg.n_fingers}")
    samples = list(load_samples(model, cfg, progress))
    if not samples:
        raise ValueError(f"no labelled sample in {out / 'labels'} has both valid and invalid checked sets")
    stage = model.stages[-1]
    for p in model.parameters():
        p.requires_grad_(False)
    for p in stage.parameters():
        p.requires_grad_(True)
    prefix = f"stages.{len(model.stages) - 1}."
    optim = torch.optim.Adam(stage.parameters(), lr=cfg.lr)
    average = WeightAverage({k: p for k, p in model.named_parameters() if p.requires_grad},
                            cfg.steps - cfg.average_last)
    conf = config_dict(cfg)
    step, history = resume(out, KIND, conf, model, optim, average=average)
    # each catalog hand and the procedural grippers as one family drawn equally often
    groups: dict[str, list[int]] = {}
    for i, s in enumerate(samples):
        groups.setdefault("procedural" if s.name.startswith("proc") else s.name, []).append(i)
    names = sorted(groups)
    rng = np.random.default_rng([cfg.seed, step])
    gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + step)

    def checkpoint() -> None:
        Checkpoint(KIND, conf, model.state_dict(), optim.state_dict(), step, history, average.state()).save(
            out / "last.pt")
        Checkpoint(KIND, ck.config | {"onpolicy": conf}, average.weights(model), None, step, history).save(
            out / "average.pt")
        plot_curves(history, out / "curves.png", f"{cfg.name}: the last stage on its own lists")

    with tqdm(total=cfg.steps, initial=step, desc=f"{cfg.name} fine-tune", disable=not progress) as bar:
        while step < cfg.steps:
            batch = [samples[groups[g][rng.integers(len(groups[g]))]]
                     for g in (names[i] for i in rng.integers(len(names), size=cfg.batch))]
            loss = onpolicy_loss(last_stage_logits(model, batch), batch, cfg.negatives, gen)
            optim.zero_grad()
            loss.backward()
            optim.step()
            step += 1
            average.update(step)
            record(history, "rank", step, loss.item())
            bar.update(1)
            bar.set_postfix(loss=f"{loss.item():.4g}")
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                checkpoint()
    if not (out / "average.pt").is_file():
        checkpoint()
    by_hand = {g: len(v) for g, v in groups.items()}
    losses = [v for _, v in history.get("rank", [])]
    metrics = {"step": step, "samples": len(samples), "samples_by_hand": by_hand, "trained": prefix,
               "loss_first_100": float(np.mean(losses[:100])) if losses else None,
               "loss_last_100": float(np.mean(losses[-100:])) if losses else None,
               "averaged_steps": average.count}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    return metrics

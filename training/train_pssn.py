"""``unigrasp train pssn``: one stage of PSSN at a time, the earlier ones frozen (paper III-C).

Stage 1 trains the object encoder, the point head (ListNet over all L points) and the normal head
(-sum n_hat . n); stage n >= 2 trains its scorer alone (ListNet over its masked K_{n-1} x K1 list),
starting from ``init``, the checkpoint of stage n - 1.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, WeightedRandomSampler

from training.config import PSSNTrainConfig, config_dict
from training.data.labels import sub_sets
from training.data.pssn_dataset import PSSNDataset, collate
from training.loop import (
    Checkpoint,
    WeightAverage,
    load_checkpoint,
    load_weights,
    plot_curves,
    record,
    resume,
    write_metrics,
)
from training.losses import listnet, normal_loss, stage_labels
from training.models.config import HAND_FEATURE_DIM, AutoencoderConfig
from training.models.pssn import PSSN, Forcing, extension_sets
from unigrasp.hands.model.hand import Hand
from unigrasp.inference.network_io import MASKED_BELOW

KIND = "pssn"
#: Settings stage 1 does not use (they shape the later stages only): a stage-1 run resumes across them.
STAGE1_INERT = ("teacher_forcing", "forced_sets", "forced_negatives", "model.set_geometry", "model.masks",
                "model.set_shape", "fit_weight", "fit_samples")
#: Entries drawn from each list for the shape-fit loss when the config leaves ``fit_samples`` null.
FIT_SAMPLES = 1024
#: A hand by name (a catalog or procedural hand of the dataset), for the shape fit; None: no fit target.
ReachHand = Callable[[str], "Hand | None"]


def hand_features(autoencoder: str | None) -> Callable[[str], np.ndarray]:
    """hand name -> (768,) from the gripper encoder (memoised); zeros without one.

    autoencoder: an autoencoder checkpoint (its encoder in PyTorch), or an exported gripper encoder
    (``models/gripper_encoder.onnx``, run by ONNX Runtime as the service runs it at registration). The
    second trains a PSSN for a new finger count in the feature space of the models already shipped,
    without their autoencoder checkpoint."""
    if autoencoder is None:
        return lambda name: np.zeros(HAND_FEATURE_DIM, dtype=np.float32)
    from training.data.hands import load_dataset_hand

    embed: Callable[[np.ndarray], np.ndarray]
    if str(autoencoder).endswith(".onnx"):
        from unigrasp.inference.pssn import OnnxHandEmbedder
        from unigrasp.inference.sessions import open_session

        onnx = OnnxHandEmbedder("gripper-encoder", "training", open_session(Path(autoencoder)))
        embed = onnx.embed
    else:
        from training.models.autoencoder import GripperAutoencoder, HandFeatureModel

        ck = load_checkpoint(autoencoder, "autoencoder")
        ae = GripperAutoencoder(AutoencoderConfig(**ck.config["model"]))
        ae.load_state_dict(ck.model)
        net = HandFeatureModel(ae.encoder).eval()

        def embed(clouds: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return net(torch.from_numpy(clouds)).numpy()

    cache: dict[str, np.ndarray] = {}

    def feature(name: str) -> np.ndarray:
        if name not in cache:
            hand = load_dataset_hand(name)
            cache[name] = embed(hand.surface_clouds(hand.configurations()).astype(np.float32))
        return cache[name]

    return feature


def reach_hands() -> ReachHand:
    """hand name -> the dataset's hand (memoised) where its fingertip shapes are covered by the shape index
    (:func:`unigrasp.grasp.reach.coverage` >= DROP_COVERAGE), else None: where the samples miss shapes the
    hand can make, "does not fit" is no negative."""
    from training.data.hands import load_dataset_hand
    from unigrasp.grasp import reach

    cache: dict[str, Hand | None] = {}

    def get(name: str) -> Hand | None:
        if name not in cache:
            hand = load_dataset_hand(name)
            cache[name] = hand if reach.coverage(hand) >= reach.DROP_COVERAGE else None
        return cache[name]

    return get


def fit_loss(logits: torch.Tensor, sets: torch.Tensor, points: torch.Tensor, normals: torch.Tensor,
             hands: list[Hand | None], samples: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """The shape-fit loss of a later stage's list: per sample with a hand, ListNet over up to ``samples``
    unmasked entries drawn at random, against targets 1 - fit distance (0 where the set does not fit; the
    distance is in tolerance units, :func:`unigrasp.grasp.reach.fit_distance`). Mean over the samples whose
    drawn entries hold a fitting set (0 when none does).

    logits (B, M) masked logits of the list, sets (B, M, n) its cloud-index sets, points and normals (B, L, 3)
    the clouds (outward normals); hands: per sample the hand, or None to skip it."""
    from unigrasp.grasp import reach

    total, count = logits.new_zeros(()), 0
    for b, hand in enumerate(hands):  # a batch of a few samples; each sample's query is vectorised
        if hand is None:
            continue
        alive = torch.nonzero(logits[b] > MASKED_BELOW).squeeze(1)
        if not len(alive):
            continue
        drawn = alive[torch.randperm(len(alive), generator=generator)[:samples]]
        d = reach.fit_distance(hand, points[b].numpy(), normals[b].numpy(), sets[b, drawn].numpy())
        target = torch.from_numpy(np.clip(1.0 - d, 0.0, 1.0)).to(logits.dtype)  # inf -> 0
        if float(target.sum()) <= 0:
            continue
        logp = torch.log_softmax(logits[b, drawn], dim=0)
        total = total - (target / target.sum() * logp).sum()
        count += 1
    return total / max(count, 1)


def list_labels(positives: list[list[torch.Tensor]], L: int, n: int, sets: torch.Tensor) -> torch.Tensor:
    """{0, 1} labels of stage n's list: sets (B, ..., n) cloud indices against each sample's positives of
    that stage -> (B, ...)."""
    return torch.stack([stage_labels(sets[b], positives[b][n - 1], L) for b in range(len(positives))])


def positive_marks(positives: list[list[torch.Tensor]], L: int, before: int) -> Forcing:
    """Teacher forcing for training stage ``before``: marks the labelled positives of every earlier stage's
    list (their members for stage 1, their sub-sets after), so that they are kept and stage ``before``'s
    list holds the positives; that stage itself and later ones are not forced."""
    return lambda n, sets: None if n >= before else list_labels(positives, L, n, sets)


def draw_at_most(sets: torch.Tensor, cap: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """At most ``cap`` of the rows of ``sets``, drawn at random without replacement (all of them if fewer)."""
    return sets[torch.randperm(len(sets), generator=generator)[:cap]] if len(sets) > cap else sets


def forced_subset(positives: list[list[torch.Tensor]], stage: int, cap: int,
                  generator: torch.Generator | None = None) -> list[list[torch.Tensor]]:
    """Per sample, the positives of stages 1 .. stage - 1 that belong to at most ``cap`` of its stage-``stage``
    positives, drawn at random: what teacher forcing keeps when it keeps only some positives.

    Forcing every positive fills the earlier lists with them (at labels revision 7 an allegro-3f sample has
    ~120 positive points and ~136 positive pairs for K = 256), so the trained stage sees lists unlike the
    ones it gets at serve time, where the frozen stages pick; a cap leaves the rest of each list to them."""
    out = []
    for pos in positives:
        last = draw_at_most(pos[stage - 1], cap, generator)
        subs = [torch.from_numpy(sub_sets(last.numpy(), n)) for n in range(1, stage)]
        out.append(subs + pos[stage - 1:])
    return out


def with_negatives(kept: list[list[torch.Tensor]], negatives: list[torch.Tensor], stage: int, cap: int,
                   generator: torch.Generator | None = None) -> list[list[torch.Tensor]]:
    """``kept`` (per sample, per stage, the sets teacher forcing keeps) with, in each stage before ``stage``,
    the parts of at most ``cap`` of the sample's negatives (M, k) too, drawn at random; the stages from
    ``stage`` on (the labels) stay as they are.

    A serve-time list of the last stage is mostly sets in force closure that the oracle rejects (the shipped
    3-finger network's first 10 sets: 95-100 % in force closure, 36 % valid for robotiq-3f, 1 % for jaco-3f,
    benchmarks/top_verdicts.py); forcing only positives fills the trained stage's list with them and with
    sets the frozen stages picked, and seldom with a near miss of that kind."""
    out = []
    for pos, every in zip(kept, negatives, strict=True):
        neg = draw_at_most(every, cap, generator)
        subs = [torch.cat([pos[n - 1], torch.from_numpy(sub_sets(neg.numpy(), n))]) for n in range(1, stage)]
        out.append(subs + pos[stage - 1:])
    return out


def stage_loss(model: PSSN, batch: dict[str, Any], stage: int, normal_weight: float,
               teacher_forcing: bool = False, forced_sets: int | None = None,
               generator: torch.Generator | None = None,
               forced_negatives: int | None = None, fit_weight: float | None = None, fit_samples: int | None = None,
               reach_hand: ReachHand | None = None) -> dict[str, torch.Tensor]:
    """The losses of ``stage`` on a collated batch: {"rank": ListNet, "normal": (stage 1), "total"}.

    teacher_forcing: the earlier stages keep the labelled positives (:func:`positive_marks`). Without it
    a positive is in stage n's list only if the frozen stages happened to keep its parts, and most lists
    hold none (no gradient). forced_sets: they keep the parts of at most that many of the stage's
    positives (:func:`forced_subset`, drawn from ``generator``); the stage's labels are all its positives.
    forced_negatives: they keep the parts of at most that many of its oracle-checked negatives too
    (:func:`with_negatives`), which stay negatives of the trained stage's list. fit_weight (later stages,
    with ``reach_hand``): adds ``fit_weight`` x :func:`fit_loss` over ``fit_samples`` entries per list, as
    "fit" in the result."""
    points, centres, hand = batch["points"], batch["centres"], batch["hand"]
    L = points.shape[1]
    positives = batch["positives"]
    force = None
    if teacher_forcing and stage > 1:
        kept = positives if forced_sets is None else forced_subset(positives, stage, forced_sets, generator)
        if forced_negatives:
            kept = with_negatives(kept, batch["negatives"], stage, forced_negatives, generator)
        force = positive_marks(kept, L, stage)
    out = model(points, centres, hand, stages=stage, normals=batch["normals"], force=force)
    if stage == 1:
        every = torch.arange(L).reshape(1, L, 1).expand(len(positives), -1, -1)
        rank = listnet(out["logits1"], list_labels(positives, L, 1, every))
        nl = normal_loss(out["normals"], batch["normals"])
        return {"rank": rank, "normal": nl, "total": rank + normal_weight * nl}
    logits = out[f"logits{stage}"]  # (B, K, K1)
    sets = extension_sets(out["s1"], out[f"prev{stage}"])
    labels = list_labels(positives, L, stage, sets)
    B = logits.shape[0]
    rank = listnet(logits.reshape(B, -1), labels.reshape(B, -1))
    if not fit_weight or reach_hand is None:
        return {"rank": rank, "total": rank}
    hands = [reach_hand(name.rsplit("/", 1)[1]) for name in batch["names"]]
    fit = fit_loss(logits.reshape(B, -1), sets.reshape(B, -1, stage), points, batch["normals"], hands,
                   FIT_SAMPLES if fit_samples is None else fit_samples, generator)
    return {"rank": rank, "fit": fit, "total": rank + fit_weight * fit}


def stage_parameters(model: PSSN, first: int) -> set[str]:
    """Names of the parameters that stages ``first`` .. N train."""
    mine = {id(p) for s in range(first, model.cfg.n_fingers + 1) for m in model.stage_modules(s)
            for p in m.parameters()}
    return {name for name, p in model.named_parameters() if id(p) in mine}


def train_pssn(cfg: PSSNTrainConfig, progress: bool = True) -> dict[str, Any]:
    """Train (or resume) stage ``cfg.stage`` of the PSSN of ``cfg``; returns the metrics written to out."""
    from tqdm import tqdm

    n = cfg.model.n_fingers
    if not 1 <= cfg.stage <= n:
        raise ValueError(f"stage must be 1..{n}, got {cfg.stage}")
    out = Path(cfg.out) / f"stage{cfg.stage}"
    torch.manual_seed(cfg.seed)
    model = PSSN(cfg.model)
    if cfg.init is not None:
        # The stage trained now and later ones may be new to the checkpoint (their parameters start fresh);
        # the frozen earlier stages may not.
        load_weights(model, load_checkpoint(cfg.init, KIND).model, cfg.init, stage_parameters(model, cfg.stage))
    elif cfg.stage > 1:
        raise ValueError(f"stage {cfg.stage} needs init: the checkpoint of stage {cfg.stage - 1}")
    for p in model.parameters():
        p.requires_grad_(False)
    groups = []
    for m in model.stage_modules(cfg.stage):
        for p in m.parameters():
            p.requires_grad_(True)
        lr = cfg.lr_normals if m is model.normal_head else cfg.lrs[min(cfg.stage, len(cfg.lrs)) - 1]
        groups.append({"params": list(m.parameters()), "lr": lr})
    optim = torch.optim.Adam(groups)
    conf = config_dict(cfg)
    first = cfg.stage == 1
    average = None
    if cfg.average_last is not None:
        if not 1 <= cfg.average_last <= cfg.steps:
            raise ValueError(f"average_last must be in 1..steps ({cfg.steps}), got {cfg.average_last}")
        average = WeightAverage({k: p for k, p in model.named_parameters() if p.requires_grad},
                                cfg.steps - cfg.average_last)
    step, history = resume(out, KIND, conf, model, optim, STAGE1_INERT if first else (),
                           stage_parameters(model, 2) if first else (), average)
    stream = cfg.seed * 1_000_003 + step  # the shuffle and the turns, resumed from the step reached
    if cfg.forced_negatives is not None and not cfg.verified_only:
        raise ValueError("forced_negatives forces the oracle-checked negatives: it needs verified_only")
    data = PSSNDataset(cfg.dataset, cfg.split, n, cfg.model.encoder.npoints, hand_features(cfg.autoencoder),
                       verified_only=cfg.verified_only, rotate_z=cfg.rotate_z, seed=stream,
                       pads=None if cfg.positive_pads is None else tuple(cfg.positive_pads))
    gen = torch.Generator().manual_seed(stream)
    reach_hand = reach_hands() if cfg.fit_weight and not first else None
    if cfg.balance_hands:
        sampler = WeightedRandomSampler(data.balanced_weights().tolist(), len(data), generator=gen)
        loader = DataLoader(data, batch_size=cfg.batch, sampler=sampler, collate_fn=collate, drop_last=False)
    else:
        loader = DataLoader(data, batch_size=cfg.batch, shuffle=True, collate_fn=collate, generator=gen,
                            drop_last=False)

    def checkpoint() -> None:
        Checkpoint(KIND, conf, model.state_dict(), optim.state_dict(), step, history,
                   None if average is None else average.state()).save(out / "last.pt")
        if average is not None:
            Checkpoint(KIND, conf, average.weights(model), None, step, history).save(out / "average.pt")
        plot_curves(history, out / "curves.png", f"{cfg.name} stage {cfg.stage}")

    model.train()
    bar = tqdm(total=cfg.steps, initial=step, desc=f"{cfg.name} stage {cfg.stage}", disable=not progress)
    while step < cfg.steps:
        for batch in loader:
            losses = stage_loss(model, batch, cfg.stage, cfg.normal_weight, cfg.teacher_forcing,
                                cfg.forced_sets, gen, cfg.forced_negatives, cfg.fit_weight, cfg.fit_samples,
                                reach_hand)
            optim.zero_grad()
            losses["total"].backward()
            optim.step()
            step += 1
            if average is not None:
                average.update(step)
            for k, v in losses.items():
                record(history, k, step, v.item())
            bar.update(1)
            bar.set_postfix(loss=f"{losses['total'].item():.4g}")
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                checkpoint()
            if step >= cfg.steps:
                break
    bar.close()
    if not (out / "last.pt").is_file():
        checkpoint()
    metrics = {"stage": cfg.stage, "step": step, "samples": len(data),
               "last_loss": history["total"][-1][1] if history.get("total") else None,
               "parameters": sum(p.numel() for p in model.parameters()),
               "averaged_steps": None if average is None else average.count}
    write_metrics(out, metrics)
    return metrics

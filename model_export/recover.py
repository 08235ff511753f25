"""A PSSN checkpoint back from an exported graph: the ONNX file's initialisers are the network's weights
under their PyTorch names (``model.<parameter>``, :class:`model_export.graphs.PSSNGraph`), and the manifest
entry holds its config. Used to start a new finger count from a shipped network when its training run is
not on the machine (``unigrasp train pssn --init <recovered>.pt``), or to export the same weights again
(``unigrasp export --add --pssn <recovered>.pt``: the entry's training record goes with them); the recovered
weights are checked with the export's own parity test before the checkpoint is written.

    python -m model_export.recover models pssn_3f.onnx runs/recovered/pssn-3.pt
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch

from model_export.bundle import fixture_hand_feature
from model_export.parity import fixture_clouds, pssn_parity
from training.loop import Checkpoint
from training.models.config import PSSNConfig
from training.models.pssn import PSSN

PREFIX = "model."


def recover_pssn(folder: Path, file: str) -> tuple[PSSN, dict[str, Any]]:
    """The network of ``folder/file`` (named by the folder's manifest) with its weights, and its entry."""
    import onnx
    from onnx import numpy_helper

    entry = next((m for m in json.loads((folder / "manifest.json").read_text())["models"] if m["file"] == file), None)
    if entry is None or entry["role"] != "pssn":
        raise ValueError(f"{folder}/manifest.json names no PSSN model {file!r}")
    net = PSSN(PSSNConfig(**entry["config"]))
    graph = onnx.load(str(folder / file)).graph
    state = {i.name[len(PREFIX):]: torch.from_numpy(numpy_helper.to_array(i).copy())
             for i in graph.initializer if i.name.startswith(PREFIX)}
    own = net.state_dict()
    missing = sorted(set(own) - set(state))
    if missing:
        raise ValueError(f"{file}: no initialiser for {missing[:5]} (and {max(0, len(missing) - 5)} more)")
    net.load_state_dict({k: state[k] for k in own})
    return net.eval(), entry


def write_recovered(folder: Path, file: str, out: Path) -> dict[str, Any]:
    """The checkpoint of ``folder/file`` at ``out``, once its weights pass the parity test (else SystemExit);
    its config is the entry's training config with the entry's model config, where it came from, the
    entry's training metrics (``recovered_metrics``: an export of it records them) and its dataset card
    (``recovered_dataset_card``: an export of it without ``--dataset-card`` keeps it). -> the parity result."""
    net, entry = recover_pssn(folder, file)
    par = pssn_parity(net, folder / file, fixture_clouds(), fixture_hand_feature(folder))
    print(f"parity against {file}: max score error {par['max_score_error']:.3g}, "
          f"top-10 equal {par['top10_equal']} (up to ties {par['top10_equal_up_to_ties']}), ok {par['ok']}")
    if not par["ok"]:
        raise SystemExit("the recovered weights do not reproduce the graph: no checkpoint written")
    training = dict(entry.get("training") or {})
    source = f"{folder / file} (sha256 {entry['sha256']})"
    if training.get("recovered_from"):  # a network recovered before (grown from another graph): keep its origin
        source += f", itself from {training['recovered_from']}"
    config = {**training, "model": entry["config"], "recovered_from": source,
              "recovered_metrics": entry.get("training_metrics"), "recovered_dataset_card": entry.get("dataset_card")}
    Checkpoint("pssn", config, net.state_dict()).save(out)
    return par


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path)
    ap.add_argument("file")
    ap.add_argument("out", type=Path)
    args = ap.parse_args()
    write_recovered(args.folder, args.file, args.out)
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()

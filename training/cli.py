"""``unigrasp train autoencoder|pssn --config ...``: registered as a sub-app through the ``unigrasp.cli``
entry points. Only typer is imported at module level; torch loads inside the commands."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Train the gripper autoencoder and PSSN (DESIGN.md section 7).", no_args_is_help=True)

ConfigOpt = Annotated[Path, typer.Option("--config", "-c", help="a shipped config by name or a YAML file")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a config field: key=value (model.x=..)")]
OutOpt = Annotated[Path | None, typer.Option(help="run folder (overrides the config's out)")]
StepsOpt = Annotated[int | None, typer.Option(help="train until this step (overrides the config's)")]
QuietOpt = Annotated[bool, typer.Option(help="no progress bar")]


def _overrides(set_: list[str] | None, **flags: object) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in set_ or []:
        key, sep, value = item.partition("=")
        if not sep:
            typer.echo(f"error: --set takes key=value, got {item!r}", err=True)
            raise typer.Exit(2)
        out[key.strip()] = value
    out.update({k: str(v) for k, v in flags.items() if v is not None})
    return out


def _load(cls: type, config: Path, overrides: dict[str, str]):  # type: ignore[no-untyped-def]
    from training.config import load_config

    try:
        return load_config(cls, config, overrides)
    except (ValueError, TypeError, OSError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None


@app.command("autoencoder")
def autoencoder_cmd(config: ConfigOpt, set_: SetOpt = None, out: OutOpt = None, steps: StepsOpt = None,
                    quiet: QuietOpt = False) -> None:
    """Train or resume the gripper autoencoder (procedural grippers x configurations, Chamfer loss)."""
    from training.config import AutoencoderTrainConfig
    from training.train_autoencoder import train_autoencoder

    cfg = _load(AutoencoderTrainConfig, config, _overrides(set_, out=out, steps=steps))
    metrics = train_autoencoder(cfg, progress=not quiet)
    typer.echo(json.dumps({k: v for k, v in metrics.items() if k != "held_out_grippers"}))
    typer.echo(f"-> {cfg.out}/last.pt")


@app.command("pssn")
def pssn_cmd(config: ConfigOpt, set_: SetOpt = None, out: OutOpt = None, steps: StepsOpt = None,
             stage: Annotated[int | None, typer.Option(help="the stage to train (overrides the config's)")] = None,
             init: Annotated[Path | None, typer.Option(help="checkpoint of the earlier stages")] = None,
             quiet: QuietOpt = False) -> None:
    """Train or resume one stage of PSSN on the grasp dataset (earlier stages frozen, from --init)."""
    from training.config import PSSNTrainConfig
    from training.train_pssn import train_pssn

    cfg = _load(PSSNTrainConfig, config, _overrides(set_, out=out, steps=steps, stage=stage, init=init))
    try:
        metrics = train_pssn(cfg, progress=not quiet)
    except ValueError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps(metrics))
    typer.echo(f"-> {cfg.out}/stage{cfg.stage}/last.pt")


@app.command("onpolicy")
def onpolicy_cmd(config: ConfigOpt, set_: SetOpt = None, out: OutOpt = None, steps: StepsOpt = None,
                 init: Annotated[Path | None, typer.Option(help="the network's checkpoint")] = None,
                 quiet: QuietOpt = False) -> None:
    """Label the network's own first last-stage sets on training clouds with the oracle, then train its last
    stage on them (training/onpolicy.py); both resume."""
    from training.config import OnPolicyConfig
    from training.onpolicy import finetune, label

    cfg = _load(OnPolicyConfig, config, _overrides(set_, out=out, steps=steps, init=init))
    try:
        labelled = label(cfg, progress=not quiet)
        metrics = finetune(cfg, progress=not quiet)
    except ValueError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps({"labels": {k: v for k, v in labelled.items() if k != "skipped"},
                           "skipped": len(labelled["skipped"])} | metrics))
    typer.echo(f"-> {cfg.out}/average.pt")

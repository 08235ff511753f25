"""``unigrasp export``: registered through the ``unigrasp.cli`` entry points (torch loads inside)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Export the networks to ONNX with a manifest (DESIGN.md section 7).")


@app.callback(invoke_without_command=True)
def export_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="models folder to write (e.g. models/)")],
    autoencoder: Annotated[Path | None, typer.Option(help="autoencoder checkpoint (default: random weights)")] = None,
    pssn: Annotated[list[Path] | None, typer.Option(help="PSSN checkpoint, one per finger count; repeatable")] = None,
    untrained: Annotated[list[int] | None, typer.Option(help="export random PSSN weights for N fingers")] = None,
    k: Annotated[list[int] | None, typer.Option(help="K per stage (one value: every stage); repeatable")] = None,
    dataset_card: Annotated[Path | None, typer.Option(help="the dataset card the models were trained on")] = None,
    accuracy: Annotated[Path | None, typer.Option(help="results/accuracy.json measured on these checkpoints")] = None,
    command: Annotated[list[str] | None, typer.Option(help="a command that made the checkpoints; repeatable")] = None,
    add: Annotated[bool, typer.Option(help="keep OUT's gripper encoder and other models; add or replace "
                                           "the --pssn finger counts")] = False,
    weights: Annotated[str, typer.Option(help="PSSN weight storage: float32, or float16 (half the file; the "
                                              "weights rounded to float16, computed in float32)")] = "float32",
) -> None:
    """Write the gripper encoder and one object encoder + PSSN per finger count, checked against PyTorch."""
    from model_export.bundle import ParityError, add_models, export_models

    if not pssn and not untrained and not (add and accuracy):
        typer.echo("error: give --pssn checkpoints or --untrained finger counts (or --add --accuracy alone: the "
                   "folder's accuracy record replaced, its models kept)", err=True)
        raise typer.Exit(2)
    if add and (autoencoder is not None or untrained):
        typer.echo("error: --add takes --pssn checkpoints only (the folder's gripper encoder stays)", err=True)
        raise typer.Exit(2)
    try:
        if add:
            path = add_models(out, pssn or [], ks=k, dataset_card=dataset_card, accuracy=accuracy, commands=command,
                              weights=weights)
        else:
            path = export_models(out, autoencoder=autoencoder, pssn=pssn, untrained=untrained, ks=k,
                                 dataset_card=dataset_card, accuracy=accuracy, commands=command, weights=weights)
    except (ParityError, ValueError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    typer.echo(f"-> {path}")

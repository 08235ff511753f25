"""``unigrasp dataset build|card|render``: registered as a sub-app by ``unigrasp/cli.py``.

Only typer is imported here at module level; the work (h5py, Ray, the oracle) loads inside the commands.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Generate, describe and draw the grasp dataset (DESIGN.md section 6).", no_args_is_help=True)


@app.command("build")
def build_cmd(
    config: Annotated[Path, typer.Option("--config", "-c", help="tiny, cpu, full (shipped) or a YAML file")],
    address: Annotated[str | None, typer.Option(help="Ray cluster address (default: local, all cores)")] = None,
    workers: Annotated[int | None, typer.Option(help="local Ray CPUs (default all); 0 = serial, no Ray")] = None,
    out: Annotated[Path | None, typer.Option(help="output folder (overrides the config's)")] = None,
    limit: Annotated[int | None, typer.Option(help="stop after this many units (resume later)")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override a config field: key=value")] = None,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Build or resume a dataset: finished shards are kept, missing, partial or stale ones (re)computed."""
    from training.data.build import build
    from training.data.config import load_config

    overrides: dict[str, str] = {}
    for item in set_ or []:
        key, sep, value = item.partition("=")
        if not sep:
            typer.echo(f"error: --set takes key=value, got {item!r}", err=True)
            raise typer.Exit(2)
        overrides[key.strip()] = value
    flags: dict[str, object] = {"address": address, "workers": workers, "out": out}
    overrides.update({key: str(value) for key, value in flags.items() if value is not None})
    try:
        cfg = load_config(config, overrides)
    except (ValueError, OSError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    r = build(cfg, limit=limit, progress=not quiet)
    for path, why in r.redone.items():
        typer.echo(f"redone {path}: {why}")
    typer.echo(f"{cfg.name}: {r.computed} units computed, {r.done_before} already done, {len(r.failed)} failed, "
               f"{r.n_checked} sets checked by the oracle in {r.wall_s:.1f} s ({r.workers}) -> {cfg.out}")
    for path, why in r.failed:
        typer.echo(f"failed {path}: {why}", err=True)
    if r.failed:
        raise typer.Exit(1)


@app.command("card")
def card_cmd(
    folder: Annotated[Path, typer.Argument(help="a dataset folder (the config's out)")],
    out: Annotated[Path | None, typer.Option("-o", "--out", help="markdown file (default FOLDER/card.md)")] = None,
    results: Annotated[bool, typer.Option(help="also write the throughput row to docs/RESULTS.md (repo root)")] = False,
    before: Annotated[Path | None, typer.Option(help="an earlier card.json: valid rates before -> after")] = None,
) -> None:
    """Counts, positives per hand and stage, generation time, relaxation rate, label agreement, size; the
    dataset targets met or missed; with --before, the per-hand change against an earlier build."""
    from training.data.card import throughput_table, write_card

    path, c = write_card(folder, out, before)
    if results:
        import sys

        if (Path.cwd() / "benchmarks" / "common.py").is_file() and str(Path.cwd()) not in sys.path:
            sys.path.insert(0, str(Path.cwd()))  # the console script does not put the repo root on the path
        try:
            from benchmarks.common import write_section
        except ImportError:
            typer.echo("error: --results needs the repository's benchmarks/ (run from the repo root)", err=True)
            raise typer.Exit(2) from None
        name = c["config"].get("name", "dataset")
        try:  # the build's --out, when it was not the config file's own
            from training.data.config import config_path, load_config

            default_out = load_config(config_path(name)).out
        except (OSError, ValueError):
            default_out = None
        build_out = "" if default_out is not None and Path(default_out) == Path(folder) else f" --out {folder}"
        compared = f" --before {before}" if before is not None else ""
        write_section(f"Dataset generation ({name})",
                      f"unigrasp dataset build --config {name}{build_out} && unigrasp dataset card "
                      f"{folder} -o {out or path} --results{compared}", throughput_table(c))
    typer.echo(f"{c['totals']['pairs']} (instance, hand) pairs, {c['totals']['positives']} positives, "
               f"{c['wall_s']:.0f} s, agreement {100 * c['agreement']:.1f} % -> {path}")


@app.command("render")
def render_cmd(
    folder: Annotated[Path, typer.Argument(help="a dataset folder")],
    sample: Annotated[int, typer.Option("--sample", "-n", min=1, help="how many pair shards to draw")] = 4,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="folder for the PNGs (default FOLDER/render)")] = None,
    seed: Annotated[int, typer.Option(help="which shards are sampled")] = 0,
) -> None:
    """PNGs of object clouds with their stored valid contact sets, one panel per hand."""
    from training.data.render import render_samples

    for p in render_samples(folder, sample, out, seed):
        typer.echo(str(p))

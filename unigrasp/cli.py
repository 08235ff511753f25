"""The ``unigrasp`` command line: inspect hands now; grasps, datasets and the service as they arrive."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="UniGrasp: grasps for any hand from its URDF or MJCF.", no_args_is_help=True)
hands_app = typer.Typer(help="Load, inspect, render and generate hands.", no_args_is_help=True)
app.add_typer(hands_app, name="hands")


def _load(source: str, fingers: str | None = None, root_link: str | None = None):  # type: ignore[no-untyped-def]
    """A hand from a file path (URDF, MJCF, .zip, .tar.gz) or a catalog name."""
    from unigrasp.errors import UniGraspError
    from unigrasp.hands.catalog import catalog, load_catalog_hand
    from unigrasp.hands.loader import HandOptions, load_hand

    try:
        if Path(source).exists():
            opts = HandOptions(fingers=tuple(fingers.split(",")) if fingers else None, root_link=root_link)
            return load_hand(Path(source), opts)
        if source in catalog():
            return load_catalog_hand(source)
    except UniGraspError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    typer.echo(f"error: {source!r} is neither a file nor a catalog hand ({', '.join(catalog())})", err=True)
    raise typer.Exit(2)


@hands_app.command("list")
def hands_list() -> None:
    """The catalog of real hands, with their fingers and DoF (loaded from the installed packages)."""
    from unigrasp.errors import UniGraspError
    from unigrasp.hands.catalog import catalog, load_catalog_hand

    typer.echo(f"{'name':16s} {'fingers':>7s} {'dof':>4s}  {'source':24s} finger tips")
    for name, entry in catalog().items():
        try:
            hand = load_catalog_hand(name)
        except (UniGraspError, ImportError) as e:
            typer.echo(f"{name:16s} {'-':>7s} {'-':>4s}  {entry.source_package:24s} unavailable: {e}")
            continue
        tips = ", ".join(f"{f.name}={f.tip_link}" for f in hand.fingers)
        typer.echo(f"{name:16s} {hand.n_fingers:7d} {hand.dof:4d}  {entry.source_package:24s} {tips}")


@hands_app.command("show")
def hands_show(
    source: Annotated[str, typer.Argument(help="a URDF/MJCF file, a .zip/.tar.gz bundle, or a catalog name")],
    fingers: Annotated[str | None, typer.Option(help="comma-separated fingertip links, in contact order")] = None,
    root_link: Annotated[str | None, typer.Option(help="cut the hand out of an arm at this link")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """Fingers, joints, tips and configurations of a hand."""
    hand = _load(source, fingers, root_link)
    C = hand.configurations()
    info = {
        "name": hand.name,
        "format": hand.format,
        "dof": hand.dof,
        "n_fingers": hand.n_fingers,
        "palm_link": hand.palm_link,
        "fingers": [
            {"name": f.name, "tip_link": f.tip_link, "joints": list(f.joints),
             "contact_offset": [round(float(v), 5) for v in hand.tip_offsets[k]],
             "contact_normal": [round(float(v), 4) for v in hand.tip_normals[k]]}
            for k, f in enumerate(hand.fingers)
        ],
        "joints": [{"name": j.name, "type": j.type, "lower": round(j.lower, 5), "upper": round(j.upper, 5),
                    "mimic": None if j.mimic is None else {"joint": j.mimic[0], "multiplier": j.mimic[1],
                                                           "offset": j.mimic[2]}} for j in hand.joints],
        "configurations": len(C),
    }
    if as_json:
        typer.echo(json.dumps(info, indent=2))
        return
    typer.echo(f"{hand.name} ({hand.format}): {hand.n_fingers} fingers, {hand.dof} independent joints, "
               f"{len(hand.joints)} movable joints, {len(C)} configurations (central + {len(C) - 1} boundary)")
    typer.echo(f"palm link: {hand.palm_link}")
    for f in info["fingers"]:  # type: ignore[attr-defined,unused-ignore]
        typer.echo(f"  finger {f['name']}: tip {f['tip_link']}, joints {', '.join(f['joints'])}")
        typer.echo(f"    contact offset {f['contact_offset']} normal {f['contact_normal']} (tip frame)")
    for j in hand.joints:
        mimic = f"  mimics {j.mimic[0]} x{j.mimic[1]:g} {j.mimic[2]:+g}" if j.mimic else ""
        typer.echo(f"  joint {j.name:32s} {j.type:10s} [{j.lower:+.4f}, {j.upper:+.4f}]{mimic}")


@hands_app.command("render")
def hands_render(
    source: Annotated[str, typer.Argument(help="a file, bundle or catalog name")],
    out: Annotated[Path, typer.Option("-o", "--out", help="PNG to write")],
    fingers: Annotated[str | None, typer.Option(help="comma-separated fingertip links")] = None,
    root_link: Annotated[str | None, typer.Option(help="cut the hand out of an arm at this link")] = None,
) -> None:
    """PNG of the hand at its central and two boundary configurations with the tip contact frames."""
    from unigrasp.hands.render import render_hand

    hand = _load(source, fingers, root_link)
    typer.echo(str(render_hand(hand, out)))


@hands_app.command("generate")
def hands_generate(
    count: Annotated[int, typer.Option(help="how many grippers")] = 10,
    out: Annotated[Path, typer.Option("--out", help="folder for the URDF files")] = Path("grippers"),
    seed: Annotated[int, typer.Option(help="base seed")] = 0,
) -> None:
    """Write procedural grippers (primitive geometry, URDF) to a folder; reproducible for a seed."""
    from tqdm import tqdm

    from unigrasp.hands.procedural import generate_grippers

    out.mkdir(parents=True, exist_ok=True)
    for name, urdf in tqdm(generate_grippers(count, seed=seed), total=count, desc="grippers", unit="hand"):
        (out / f"{name}.urdf").write_text(urdf)
    typer.echo(f"wrote {count} grippers to {out}")


if __name__ == "__main__":
    app()

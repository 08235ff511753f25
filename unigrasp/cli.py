"""The ``unigrasp`` command line: inspect hands now; grasps, datasets and the service as they arrive."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="UniGrasp: grasps for any hand from its URDF or MJCF.", no_args_is_help=True)
hands_app = typer.Typer(help="Load, inspect, render and generate hands.", no_args_is_help=True)
app.add_typer(hands_app, name="hands")
grasp_app = typer.Typer(help="Plan and draw grasps (the analytic baseline until the network lands).",
                        no_args_is_help=True)
app.add_typer(grasp_app, name="grasp")


def _plugins() -> None:
    """Sub-commands of the other layers (``unigrasp dataset`` from ``training``...), found through the
    ``unigrasp.cli`` entry points of pyproject.toml: ``unigrasp`` never imports those layers by name
    (dependencies point one way). A plugin whose extras are missing says how to install them."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="unigrasp.cli"):
        try:
            sub = ep.load()
        except ImportError as e:
            why = str(e)
            sub = typer.Typer(help=f"unavailable here: {why}")

            @sub.callback(invoke_without_command=True)
            def _missing(why: str = why) -> None:
                typer.echo(f"error: these commands are unavailable ({why}); install the extras: "
                           "pip install 'unigrasp[data,dist]'", err=True)
                raise typer.Exit(2)
        app.add_typer(sub, name=ep.name)


_plugins()


# The hand options every command that loads a hand takes (hands show/render/export, grasp plan/render).
FingersOpt = Annotated[str | None, typer.Option(help="comma-separated fingertip links, in contact order")]
RootLinkOpt = Annotated[str | None, typer.Option(help="cut the hand out of an arm at this link")]
ContactOpt = Annotated[list[str] | None, typer.Option(
    "--contact", help="contact frame override LINK=ox,oy,oz,nx,ny,nz (tip link frame, metres); repeatable")]
OptionsOpt = Annotated[Path | None, typer.Option(
    "--options", help="API options JSON file (name, fingers, root_link, contact_frames); flags override it")]
PackagePathOpt = Annotated[list[Path] | None, typer.Option(
    "--package-path", help="folder searched for package:// references (a ROS workspace, a package); "
    "repeatable; UNIGRASP_PACKAGE_PATH adds more, installed packages come last")]


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)


def _contact_frames(contact: list[str] | None):  # type: ignore[no-untyped-def]
    from unigrasp.hands.model.options import ContactFrameSpec

    out = {}
    for item in contact or []:
        link, _, numbers = item.rpartition("=")
        try:
            v = [float(t) for t in numbers.split(",")]
        except ValueError:
            v = []
        if not link or len(v) != 6 or not all(map(math.isfinite, v)):
            raise _fail(f"--contact {item!r}: expected LINK=ox,oy,oz,nx,ny,nz")
        out[link] = ContactFrameSpec((v[0], v[1], v[2]), (v[3], v[4], v[5]))
    return out


def _load(source: str, fingers: str | None = None, root_link: str | None = None,  # type: ignore[no-untyped-def]
          contact: list[str] | None = None, options: Path | None = None, package_path: list[Path] | None = None):
    """A hand from a file path (URDF, MJCF, .zip, .tar.gz) or a catalog name, with the user's options.

    For a catalog hand the options change its entry's (named fingers drop the entry's finger names).
    ``package://`` references not in the bundle are looked for in ``--package-path``, then in
    ``UNIGRASP_PACKAGE_PATH`` (read here, never by the core), then in installed packages.
    """
    import dataclasses
    import os

    from unigrasp.errors import UniGraspError
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.model.options import HandOptions, options_from_api
    from unigrasp.hands.sources.catalog import catalog, catalog_bundle, load_catalog_hand
    from unigrasp.hands.sources.packages import package_resolver, split_search_path
    from unigrasp.hands.upload.bundle import open_bundle

    try:
        base = HandOptions()
        if options is not None:
            try:
                base = options_from_api(json.loads(options.read_text()))
            except (OSError, json.JSONDecodeError) as e:
                raise _fail(f"--options {options}: {e}") from None
        frames = {**base.contact_frames, **_contact_frames(contact)}
        changes: dict[str, object] = {"contact_frames": frames} if frames else {}
        if fingers or base.fingers:
            changes["fingers"] = tuple(fingers.split(",")) if fingers else base.fingers
            changes["finger_names"] = None
        if root_link or base.root_link:
            changes["root_link"] = root_link or base.root_link
        if base.name:
            changes["name"] = base.name
        if Path(source).exists():
            search = list(package_path or []) + split_search_path(os.environ.get("UNIGRASP_PACKAGE_PATH"))
            with open_bundle(Path(source), package_resolver=package_resolver(search)) as bundle:
                return load_hand(bundle, dataclasses.replace(base, **changes))  # type: ignore[arg-type]
        if source in catalog():
            if not changes:
                return load_catalog_hand(source)
            entry = catalog()[source]
            if "contact_frames" in changes:
                changes["contact_frames"] = {**entry.options.contact_frames, **frames}
            return load_hand(catalog_bundle(source), dataclasses.replace(entry.options, **changes))  # type: ignore[arg-type]
    except UniGraspError as e:
        raise _fail(str(e)) from None
    raise _fail(f"{source!r} is neither a file nor a catalog hand ({', '.join(catalog())})")


@hands_app.command("list")
def hands_list() -> None:
    """The catalog of real hands, with their fingers and DoF (loaded from the installed packages)."""
    from unigrasp.errors import UniGraspError
    from unigrasp.hands.sources.catalog import catalog, load_catalog_hand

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
    fingers: FingersOpt = None,
    root_link: RootLinkOpt = None,
    contact: ContactOpt = None,
    options: OptionsOpt = None,
    package_path: PackagePathOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """Fingers, joints, tips, configurations and loader warnings of a hand."""
    hand = _load(source, fingers, root_link, contact, options, package_path)
    warnings = list(hand.info.get("warnings", []))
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
        "warnings": warnings,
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
    for w in warnings:
        typer.echo(f"warning: {w}")


@hands_app.command("render")
def hands_render(
    source: Annotated[str, typer.Argument(help="a file, bundle or catalog name")],
    out: Annotated[Path, typer.Option("-o", "--out", help="PNG to write")],
    fingers: FingersOpt = None,
    root_link: RootLinkOpt = None,
    contact: ContactOpt = None,
    options: OptionsOpt = None,
    package_path: PackagePathOpt = None,
) -> None:
    """PNG of the hand at its central and two boundary configurations with the tip contact frames."""
    from unigrasp.hands.render import render_hand

    hand = _load(source, fingers, root_link, contact, options, package_path)
    typer.echo(str(render_hand(hand, out)))


@hands_app.command("generate")
def hands_generate(
    count: Annotated[int, typer.Option(help="how many grippers")] = 10,
    out: Annotated[Path, typer.Option("--out", help="folder for the URDF files")] = Path("grippers"),
    seed: Annotated[int, typer.Option(help="base seed (the stream: from 100 on, 4- and 5-finger hands)")] = 0,
    linkage_share: Annotated[float, typer.Option(min=0.0, max=1.0, help="share of 4-bar linkage grippers "
                                                 "(0: the historical grippers, byte for byte)")] = 0.0,
) -> None:
    """Write procedural grippers (primitive geometry, URDF) to a folder; reproducible for a seed."""
    from tqdm import tqdm

    from unigrasp.hands.sources.procedural import generate_grippers

    out.mkdir(parents=True, exist_ok=True)
    grippers = generate_grippers(count, seed=seed, linkage_share=linkage_share)
    for name, urdf in tqdm(grippers, total=count, desc="grippers", unit="hand"):
        (out / f"{name}.urdf").write_text(urdf)
    typer.echo(f"wrote {count} grippers to {out}")


@hands_app.command("export")
def hands_export(
    source: Annotated[str, typer.Argument(help="a URDF/MJCF file, a .zip/.tar.gz bundle, or a catalog name")],
    out: Annotated[Path, typer.Option("-o", "--out", help="a .zip file, or a folder, for the URDF bundle")],
    fingers: FingersOpt = None,
    root_link: RootLinkOpt = None,
    contact: ContactOpt = None,
    options: OptionsOpt = None,
    package_path: PackagePathOpt = None,
) -> None:
    """Write the URDF the loader built (MJCF compiled, arm cut, couplings as <mimic>) with its meshes as STL,
    and the API options that reload the same hand (options.json; X.options.json beside X.zip)."""
    from unigrasp.hands.model.export import write_export

    hand = _load(source, fingers, root_link, contact, options, package_path)
    for path in write_export(hand, out):
        typer.echo(f"{path}  ({path.stat().st_size} bytes)")


def _plane(text: str | None):  # type: ignore[no-untyped-def]
    if text is None:
        return None
    try:
        v = [float(t) for t in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 4 or not all(map(math.isfinite, v)) or math.hypot(*v[:3]) == 0:
        typer.echo("error: --support-plane takes nx,ny,nz,offset (plane normal . x = offset)", err=True)
        raise typer.Exit(2)
    import numpy as np

    return np.array(v[:3]), v[3]


def _plan(hand, cloud: Path, top_k: int, support_plane: str | None, timeout: float, seed: int):  # type: ignore[no-untyped-def]
    from unigrasp.clouds.io import read_cloud
    from unigrasp.errors import UniGraspError
    from unigrasp.grasp.baseline import plan_baseline

    plane = _plane(support_plane)
    try:
        points, normals = read_cloud(cloud)
    except UniGraspError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    if normals is None:
        from unigrasp.clouds.normals import estimate_normals

        normals = estimate_normals(points)
    result = plan_baseline(hand, points, normals, top_k=top_k, support_plane=plane, timeout_s=timeout, seed=seed)
    return hand, points, normals, result


def _report(hand, points, result, top_k: int, support_plane: str | None, timeout: float) -> None:  # type: ignore[no-untyped-def]
    """The stage counts of a plan (API ``stats``, with how many sets were checked) and, when it returned
    fewer than ``top_k`` grasps or the cloud is not in metres, why (:func:`unigrasp.grasp.explain.explain`)."""
    from unigrasp.grasp.explain import explain, stage_counts

    typer.echo("stages: " + stage_counts(result.stats, result.candidates_evaluated, len(result.grasps)))
    for hint in explain(result.stats, returned=len(result.grasps), top_k=top_k, evaluated=result.candidates_evaluated,
                        points=points, support_plane=_plane(support_plane), hand=hand, timeout_s=timeout):
        typer.echo(f"hint ({hint.code}): {hint.message}")


@grasp_app.command("plan")
def grasp_plan(
    hand: Annotated[str, typer.Argument(help="a catalog hand or a URDF/MJCF file or bundle")],
    cloud: Annotated[Path, typer.Argument(help="object cloud: .ply, .pcd, .npy or .xyz (normals optional)")],
    out: Annotated[Path, typer.Option("-o", "--out", help="JSON file for the grasps (API response form)")],
    top_k: Annotated[int, typer.Option(min=1, max=100, help="how many grasps")] = 10,
    support_plane: Annotated[str | None, typer.Option(help="table the hand stays above: nx,ny,nz,offset")] = None,
    timeout: Annotated[float, typer.Option(help="seconds before giving up (the paper's 10 s)")] = 10.0,
    seed: Annotated[int, typer.Option(help="makes results repeatable")] = 0,
    fingers: FingersOpt = None,
    root_link: RootLinkOpt = None,
    contact: ContactOpt = None,
    options: OptionsOpt = None,
    package_path: PackagePathOpt = None,
) -> None:
    """Plan grasps with the analytic baseline and write them in the API's response form."""
    from unigrasp.grasp.response import response_json

    loaded = _load(hand, fingers, root_link, contact, options, package_path)
    h, points, normals, result = _plan(loaded, cloud, top_k, support_plane, timeout, seed)
    body = response_json(h, h.name, points, normals, result.grasps, result.candidates_evaluated, result.timing_ms,
                         {"name": "unigrasp-baseline", "version": __import__("unigrasp").__version__},
                         stats=result.stats.as_dict())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(body, indent=2) + "\n")
    typer.echo(f"{len(result.grasps)} grasp(s), {result.candidates_evaluated} candidates checked, "
               f"{result.timing_ms['total']:.0f} ms -> {out}")
    _report(h, points, result, top_k, support_plane, timeout)


@grasp_app.command("render")
def grasp_render(
    hand: Annotated[str, typer.Argument(help="a catalog hand or a URDF/MJCF file or bundle")],
    cloud: Annotated[Path, typer.Argument(help="object cloud file")],
    out: Annotated[Path, typer.Option("-o", "--out", help="PNG to write (a .glb name writes the 3-D scene instead)")],
    grasps: Annotated[Path | None, typer.Option(help="grasps JSON from `grasp plan` (else plan now)")] = None,
    glb: Annotated[Path | None, typer.Option(help="also write the scene as binary glTF: hand at each grasp, "
                                             "cloud, contacts and normals, for any 3-D viewer")] = None,
    columns: Annotated[int | None, typer.Option(min=1, help="grasps per row of the picture (default up to 4)")] = None,
    top_k: Annotated[int, typer.Option(min=1, max=100, help="grasps to plan when --grasps is not given")] = 4,
    support_plane: Annotated[str | None, typer.Option(help="nx,ny,nz,offset")] = None,
    timeout: Annotated[float, typer.Option(help="seconds before giving up, when planning")] = 10.0,
    seed: Annotated[int, typer.Option()] = 0,
    fingers: FingersOpt = None,
    root_link: RootLinkOpt = None,
    contact: ContactOpt = None,
    options: OptionsOpt = None,
    package_path: PackagePathOpt = None,
) -> None:
    """Every grasp given (or planned): a PNG grid of the cloud, contacts and the hand's shaded meshes at its
    IK pose, and/or a GLB scene (same hand options as plan)."""
    import numpy as np

    from unigrasp.grasp.render import render_grasps, write_glb
    from unigrasp.grasp.response import Grasp, pose_from_json

    loaded = _load(hand, fingers, root_link, contact, options, package_path)
    if grasps is None:
        h, points, normals, result = _plan(loaded, cloud, top_k, support_plane, timeout, seed)
        _report(h, points, result, top_k, support_plane, timeout)
        found = result.grasps
    else:
        from unigrasp.clouds.io import read_cloud

        h = loaded
        points, normals = read_cloud(cloud)
        body = json.loads(grasps.read_text())
        if normals is None:  # draw the contact normals the grasps carry
            normals = np.zeros_like(points)
            for g in body["grasps"]:
                for c in g["contacts"]:
                    normals[c["index"]] = c["normal"]
        found = []
        for g in body["grasps"]:
            q = g["joint_positions"]
            if g["hand_pose"] is None or q is None:  # a grasp without IK: its contacts only
                found.append(Grasp(np.array([c["index"] for c in g["contacts"]]), None, None, None, g["quality"],
                                   g["score"], None))
                continue
            R, t = pose_from_json(g["hand_pose"])
            x = np.array([q[j] for j in h.tree.independent])
            pads = [c.get("pad_offset") for c in g["contacts"]]
            found.append(Grasp(np.array([c["index"] for c in g["contacts"]]), R, t, x, g["quality"], g["score"],
                               (g["ik_error_mm"] or 0.0) / 1e3,
                               None if any(p is None for p in pads) else np.array(pads, dtype=float)))
    scenes = [p for p in (out if out.suffix.lower() == ".glb" else None, glb) if p is not None]
    if out.suffix.lower() != ".glb":
        typer.echo(str(render_grasps(h, points, normals, found, out, columns=columns)))
    for path in dict.fromkeys(scenes):
        typer.echo(str(write_glb(h, points, normals, found, path)))


clouds_app = typer.Typer(help="Object clouds: render them from the project's objects.", no_args_is_help=True)
app.add_typer(clouds_app, name="clouds")


@clouds_app.command("render")
def clouds_render(
    object_id: Annotated[str, typer.Argument(help="a procedural object (proc_box_0000, proc_cylinder_0003, ...) "
                                                  "or a Bullet one (bullet_042, needs unigrasp[data])")],
    out: Annotated[Path, typer.Option("-o", "--out", help=".ply, .pcd, .npy or .xyz to write")],
    scale: Annotated[int, typer.Option(min=0, max=4, help="which of the 5 sizes (longest side 5 to 25 cm)")] = 1,
    views: Annotated[int, typer.Option(min=1, help="8: the fused table-top views; 1: one camera")] = 8,
    seed: Annotated[int, typer.Option(help="camera ring turn and FPS start")] = 0,
) -> None:
    """Render an object resting on a table (z = 0) into a cloud with its surface normals, in metres."""
    from unigrasp.clouds.io import write_cloud
    from unigrasp.clouds.objects.instances import object_instance
    from unigrasp.clouds.objects.pose import ObjectDefectError
    from unigrasp.clouds.render import single_view_cloud

    try:
        inst = object_instance(object_id, scale)
    except (KeyError, ValueError, ObjectDefectError, ImportError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    cloud = inst.cloud(seed=seed) if views > 1 else single_view_cloud(inst.mesh, seed=seed)
    write_cloud(out, cloud.points, cloud.normals)
    typer.echo(f"{out}: {len(cloud.points)} points of {inst.instance_id} ({inst.longest_side * 100:.0f} cm)")

def shipped_models_dir() -> Path | None:
    """The models/ folder shipped beside the package (a checkout or an editable install), if it has a manifest."""
    d = Path(__file__).resolve().parents[1] / "models"
    return d if (d / "manifest.json").is_file() else None


@app.command("serve")
def serve(
    host: Annotated[str, typer.Option(help="address to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="port")] = 8000,
    workers: Annotated[int, typer.Option(help="uvicorn processes (share hands through Redis when > 1)")] = 1,
    log_level: Annotated[str, typer.Option(help="uvicorn log level")] = "info",
    models: Annotated[Path | None, typer.Option(
        help="folder with manifest.json and the ONNX models (default: UNIGRASP_MODELS_DIR, else the shipped "
             "models/ of this checkout when it has them; an empty UNIGRASP_MODELS_DIR serves the baseline only)")
    ] = None,
) -> None:
    """Start the HTTP service (settings from UNIGRASP_* environment variables; see the README)."""
    import os

    if models is not None:
        os.environ["UNIGRASP_MODELS_DIR"] = str(models)
    elif "UNIGRASP_MODELS_DIR" not in os.environ and (shipped := shipped_models_dir()) is not None:
        os.environ["UNIGRASP_MODELS_DIR"] = str(shipped)
    try:
        import uvicorn

        from service.app import create_app  # noqa: F401 - fail here, with a clear message, if it cannot load
    except ImportError as e:
        typer.echo(f"error: the service cannot start ({e}); reinstall: pip install unigrasp", err=True)
        raise typer.Exit(2) from None
    uvicorn.run("service.app:create_app", factory=True, host=host, port=port, workers=workers, log_level=log_level,
                timeout_graceful_shutdown=30)


@app.command("openapi")
def openapi(
    out: Annotated[Path, typer.Option("-o", "--out", help="file to write")] = Path("openapi.yaml"),
) -> None:
    """Write the service's OpenAPI document (YAML), generated from the app."""
    from service.openapi import write_openapi

    write_openapi(out)
    typer.echo(str(out))

if __name__ == "__main__":
    app()

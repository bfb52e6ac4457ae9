#!/usr/bin/env python
"""Build an object's assets (reference surface, visual mesh, convex hulls, object.xml, meta.json).

    scripts/build_assets.py my_part.stl --name part     # -> ~/.cache/tactilepose/objects/part/
    scripts/build_assets.py scan.ply --name cup --size 0.12 --out /tmp/objects
    scripts/build_assets.py bunny --out assets          # regenerate the bundled bunny (make assets)
    scripts/build_assets.py can.stl --symmetry continuous:z+flip   # declare, don't detect

The assets go to ``<--out>/<name>/``; ``--out`` defaults to the user cache the env already
builds mesh files into (``$XDG_CACHE_HOME/tactilepose/objects``, ``~/.cache`` by default), never
into the source tree or an installed package: the bundled ``assets/`` is written only when named
(``--out assets``). Pass the printed directory to the env, e.g.
``gymnasium.make("TactilePose-v0", object="~/.cache/tactilepose/objects/part")`` (names alone
find only the bundled objects). Unset options take the defaults of
``envs.asset_pipeline.build_object_assets``. ``--symmetry`` declares the object's rotation
symmetry (``none``, ``auto`` = detect (the default), ``continuous:AXIS[+flip]``,
``discrete:GEN[;GEN...]``; see ``envs.symmetry.symmetry_from_arg``).
"""

from __future__ import annotations

import argparse
import json
import logging
import pathlib
import time

from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from envs import asset_pipeline
from envs.objects import cache_dir
from envs.symmetry import describe_symmetry, symmetry_from_arg

STAGES = ("load", "repair", "normalize", "decimate", "coacd", "stats", "symmetry", "write")
OPTIONS = {  # flag: (build_object_assets keyword, type, help)
    "--size": ("target_size", float, "longest bounding-box side, m (default: keep the metres)"),
    "--visual-faces": ("visual_faces", int, "faces of the visual mesh"),
    "--reference-faces": ("reference_faces", int, "faces of the reference surface"),
    "--threshold": ("coacd_threshold", float, "CoACD concavity threshold (lower: more hulls)"),
    "--max-hulls": ("max_hulls", int, "cap on the hull count (-1: none)"),
    "--max-hull-vertices": ("max_hull_vertices", int, "CoACD vertex cap per hull"),
    "--seed": ("seed", int, "CoACD and statistics seed"),
    "--source-label": ("source_label", str, "how meta.json names the source (default: path)"),
    "--licence": ("licence", str, "the source's licence, recorded in meta.json"),
}


def main(argv: list[str] | None = None) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    parser.add_argument("mesh", help="'bunny' (the bundled Stanford bunny) or an OBJ/STL/PLY file")
    parser.add_argument("--name", help="asset name (default: 'bunny' or the file's stem)")
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        help="parent directory (default: the user cache, $XDG_CACHE_HOME/tactilepose/objects; "
        "'--out assets' rewrites the bundled assets)",
    )
    for flag, (_, kind, text) in OPTIONS.items():
        parser.add_argument(flag, type=kind, help=text)
    parser.add_argument(
        "--symmetry",
        default="auto",
        help="the object's rotation symmetry: none, auto (detect; default), continuous:x|y|z"
        "|ax,ay,az[+flip], discrete:GEN[;GEN...] with GEN = AXIS@DEG or w,x,y,z",
    )
    args = parser.parse_args(argv)
    try:
        symmetry = symmetry_from_arg(args.symmetry)
    except ValueError as err:
        parser.error(str(err))
    out_dir = cache_dir() if args.out is None else args.out.expanduser()
    params = {
        key: getattr(args, flag[2:].replace("-", "_")) for flag, (key, _, _) in OPTIONS.items()
    }
    params = {key: value for key, value in params.items() if value is not None}
    if args.mesh == "bunny" and not pathlib.Path(args.mesh).is_file():
        source, name = asset_pipeline.bunny_source_path(), args.name or "bunny"
        params.setdefault("target_size", asset_pipeline.BUNNY_SIZE)
    else:
        source, name = pathlib.Path(args.mesh), args.name or pathlib.Path(args.mesh).stem

    t0 = time.perf_counter()
    with tqdm(total=len(STAGES), desc=name, unit="stage") as bar, logging_redirect_tqdm():

        def progress(stage: str) -> None:
            bar.update(0 if stage == STAGES[0] else 1)
            bar.set_postfix_str(stage)

        try:
            out = asset_pipeline.build_object_assets(
                source, name, out_dir, progress=progress, symmetry=symmetry, **params
            )
        except ValueError as err:
            parser.error(str(err))
        bar.update(bar.total - bar.n)
    meta = json.loads((out / "meta.json").read_text())
    d = meta["surface_distance"]["contact_to_reference"]
    tqdm.write(
        f"{out}: {meta['hull_count']} hulls, extents {[round(x, 4) for x in meta['extents']]} m; "
        f"contacts to reference surface: median {d['median'] * 1e3:.3f}, p90 {d['p90'] * 1e3:.3f}"
        f", max {d['max'] * 1e3:.3f} mm; symmetry {describe_symmetry(meta['symmetry'])} "
        f"({meta['symmetry'].get('source', 'declared')}); {time.perf_counter() - t0:.1f} s\n"
        f"use it with gymnasium.make('TactilePose-v0', object={str(out)!r})"
    )


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    main()

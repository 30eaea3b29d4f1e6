"""`probefield scenes list|show|schema|validate`: the built-in scenes and any scene file.

Each subcommand is one `_add_*` function in SUBCOMMANDS that adds its parser to the
`scenes` subparsers and sets `handler`; a new subcommand (e.g. `render`) is one more entry.
Only the schema and YAML are imported here, never the simulator.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from probefield.cli import config_cmd
from probefield.cli.errors import CliError
from probefield.cli.tables import format_table
from probefield.plugin_host import shared_registry
from probefield.scenes import LoadedScene, SceneError, builtin_scene_names, load_scene
from probefield.scenes.schema import (
    Box,
    Capsule,
    CategoricalProperty,
    Cloth,
    Cylinder,
    Ellipsoid,
    MeshShape,
    Physics,
    Property,
    SceneObject,
    Sphere,
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "scenes", help="list, show and validate scenes (built-in names or .yaml files)"
    )
    parser.set_defaults(handler=list_scenes, json=False)
    sub = parser.add_subparsers(dest="scenes_command", metavar="SUBCOMMAND")
    for add in SUBCOMMANDS:
        add(sub)


def _load(name_or_path: str) -> LoadedScene:
    try:
        return load_scene(name_or_path)
    except SceneError as exc:
        raise CliError(str(exc)) from exc


# --- list -------------------------------------------------------------------------------


def _add_list(sub: argparse._SubParsersAction) -> None:
    cmd = sub.add_parser("list", help="the built-in scenes")
    cmd.add_argument("--json", action="store_true", help="print JSON instead of a table")
    cmd.set_defaults(handler=list_scenes)


def _summary(name: str) -> dict[str, Any]:
    try:
        loaded = load_scene(name)
    except SceneError as exc:
        return {"name": name, "description": "", "objects": 0, "properties": [],
                "file": None, "error": str(exc)}
    scene = loaded.scene
    return {
        "name": scene.name,
        "description": scene.description,
        "objects": len(scene.objects),
        "properties": list(scene.properties),
        "file": str(loaded.source),
        "error": None,
    }


def list_scenes(args: argparse.Namespace) -> int:
    summaries = [_summary(name) for name in builtin_scene_names()]
    if args.json:
        print(json.dumps(summaries, indent=2))
        return 0
    rows = [
        [s["name"], s["objects"], ",".join(s["properties"]) or "-",
         s["description"] if s["error"] is None else f"BROKEN: {s['error']}"]
        for s in summaries
    ]
    print(format_table(["NAME", "OBJECTS", "PROPERTIES", "DESCRIPTION"], rows))
    return 0


# --- show -------------------------------------------------------------------------------


def _add_show(sub: argparse._SubParsersAction) -> None:
    cmd = sub.add_parser("show", help="everything about one scene: objects, physics, properties")
    cmd.add_argument("scene", metavar="NAME|FILE", help="built-in scene name or .yaml path")
    cmd.add_argument("--json", action="store_true", help="print the validated scene as JSON")
    cmd.set_defaults(handler=show_scene)


def _num(value: float) -> str:
    return f"{value:g}"


def _vec(values: tuple[float, ...]) -> str:
    return "(" + ", ".join(_num(v) for v in values) + ")"


def shape_text(shape: object) -> str:
    if isinstance(shape, Box):
        return "box " + " x ".join(_num(v) for v in shape.size)
    if isinstance(shape, Cylinder):
        return f"cylinder r {_num(shape.radius)} h {_num(shape.height)}"
    if isinstance(shape, Sphere):
        return f"sphere r {_num(shape.radius)}"
    if isinstance(shape, Capsule):
        return f"capsule r {_num(shape.radius)} l {_num(shape.length)}"
    if isinstance(shape, Ellipsoid):
        return "ellipsoid radii " + _vec(shape.radii)
    if isinstance(shape, MeshShape):
        return f"mesh {shape.file}" + ("" if shape.scale == 1 else f" x{_num(shape.scale)}")
    if isinstance(shape, Cloth):
        return (f"cloth {_num(shape.size[0])} x {_num(shape.size[1])} "
                f"grid {shape.grid[0]}x{shape.grid[1]}")
    return type(shape).__name__


def mass_text(physics: Physics) -> str:
    if physics.mass_kg is not None:
        text = f"{_num(physics.mass_kg)} kg"
    elif physics.density is not None:
        text = f"{_num(physics.density)} kg/m^3"
    else:
        text = "-"
    extra = sum(p.mass_kg for p in physics.point_masses)
    return text + (f" + {_num(extra)} kg point mass" if extra else "")


def property_text(prop: Property) -> str:
    if isinstance(prop, CategoricalProperty):
        text = f"categorical from {prop.source}: {'/'.join(prop.classes)}"
        if prop.thresholds_n_per_m:
            text += ", thresholds " + ", ".join(_num(t) for t in prop.thresholds_n_per_m) + " N/m"
    else:
        text = f"continuous from {prop.source} ({prop.unit})"
    return text + (f", extra_name {prop.extra_name}" if prop.extra_name else "")


def _object_row(obj: SceneObject) -> list[str]:
    physics = obj.physics
    stiffness = physics.stiffness_n_per_m
    extras = ", ".join(f"{k}={v}" for k, v in obj.properties.items())
    return [
        obj.name, shape_text(obj.shape), _vec(obj.pose.position), _vec(obj.pose.euler_deg),
        mass_text(physics), _num(physics.friction),
        "rigid" if stiffness is None else f"{_num(stiffness)} N/m",
        "yes" if physics.fixed else "no", obj.material or "-", extras or "-",
    ]


def _print_scene(loaded: LoadedScene) -> None:
    scene, table, camera = loaded.scene, loaded.scene.table, loaded.scene.camera
    print(f"{scene.name}: {scene.description or '(no description)'}")
    print(f"  file:   {loaded.source}")
    print(f"  table:  {_num(table.size[0])} x {_num(table.size[1])} m centred at "
          f"{_vec(table.center)}, top at z {_num(table.height)}, friction "
          f"{_num(table.friction)}, class {table.material}")
    print(f"  camera: {camera.width}x{camera.height}, fx {_num(camera.fx)} fy {_num(camera.fy)}")
    print("  properties:" if scene.properties else "  properties: none")
    for name, prop in scene.properties.items():
        print(f"    {name}: {property_text(prop)}")
    print(f"  views: {', '.join(_vec(v.position) for v in scene.views) or 'none'}")
    print("  objects (positions in m, world frame; euler in deg, xyz):")
    headers = ["NAME", "SHAPE (m)", "POSITION", "EULER", "MASS", "FRICTION", "STIFFNESS",
               "FIXED", "MATERIAL", "PROPERTIES"]
    table_text = format_table(headers, [_object_row(o) for o in scene.objects])
    print("\n".join("    " + line for line in table_text.splitlines()))


def show_scene(args: argparse.Namespace) -> int:
    loaded = _load(args.scene)
    if args.json:
        print(json.dumps({"file": str(loaded.source), **loaded.scene.model_dump(mode="json")},
                         indent=2))
        return 0
    _print_scene(loaded)
    return 0


# --- schema, validate: `probefield config schema scene` / `config validate --kind scene` --


def _add_schema(sub: argparse._SubParsersAction) -> None:
    cmd = sub.add_parser("schema", help="print the JSON Schema of a scene file "
                         "(= config schema scene)")
    cmd.set_defaults(handler=config_cmd.print_schema, kind="scene")


def _add_validate(sub: argparse._SubParsersAction) -> None:
    cmd = sub.add_parser("validate", help="check a scene file; exit 2 naming each problem "
                         "(= config validate --kind scene)")
    cmd.add_argument("file", metavar="FILE", help="scene .yaml file (or built-in name)")
    cmd.set_defaults(handler=config_cmd.validate_file, kind="scene")


#: One entry per `scenes` subcommand; `scenes render` (the simulator's) joins here.
def _add_render(sub: argparse._SubParsersAction) -> None:
    cmd = sub.add_parser(
        "render", help="write RGB, depth and ground-truth images of the scene's views"
    )
    cmd.add_argument("scene", metavar="NAME|FILE")
    cmd.add_argument("--out", type=Path, help="output directory (default: renders/SCENE, "
                     "SCENE the scene's name)")
    cmd.add_argument("--seed", type=int, default=0)
    cmd.add_argument("--no-noise", action="store_true", help="render without sensor noise")
    cmd.set_defaults(handler=render_scene)


def render_scene(args: argparse.Namespace) -> int:
    loaded = _load(args.scene)
    if args.out is None:
        args.out = Path("renders") / loaded.scene.name
    from probefield.sim.factory import make_sim_robot
    from probefield.sim.scene_builder import WRIST_CAMERA
    from probefield.sim.scene_images import write_view

    robot = make_sim_robot(loaded, seed=args.seed, registry=shared_registry())
    try:
        views = [WRIST_CAMERA, *robot.world.view_cameras]
        for view in views:
            frame = robot.capture(view, noise=not args.no_noise)
            files = write_view(args.out, view, frame, robot.ground_truth(frame), loaded.scene)
            print(f"{view}: {len(files)} files")
    finally:
        robot.close()
    print(f"wrote {args.out}")
    return 0


def _add_generate(sub: argparse._SubParsersAction) -> None:
    from probefield.scenes.generated import FAMILIES

    cmd = sub.add_parser(
        "generate", help="write a generated scene of a family (gen:FAMILY:N names it too)",
        description="Draw a scene of FAMILY from seed N: 4-10 objects, their shapes, sizes, "
        "poses, clutter, colours and the table. The same seed gives the same file on any "
        "machine; gen:FAMILY:N names that scene wherever a scene name goes.")
    cmd.add_argument("family", choices=sorted(FAMILIES))
    cmd.add_argument("--seed", type=int, default=0, metavar="N")
    cmd.add_argument("--out", type=Path, metavar="FILE", help="write the scene file here "
                     "(its mesh files beside it); default: print it")
    cmd.set_defaults(handler=generate_scene)


def generate_scene(args: argparse.Namespace) -> int:
    from probefield.scenes import generated

    try:
        text, meshes = generated.generate(args.family, args.seed)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.out is None:
        if meshes:
            raise CliError(f"gen:{args.family}:{args.seed} has mesh files "
                           f"({', '.join(meshes)}): give --out FILE to write them beside it")
        print(text, end="")
        return 0
    generated.write(args.family, args.seed, args.out)
    print(f"wrote {args.out}" + (f" and {len(meshes)} mesh file(s)" if meshes else ""))
    return 0


SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_list, _add_show, _add_schema, _add_validate, _add_render, _add_generate,
)

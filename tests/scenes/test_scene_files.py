"""Scene files: the built-ins are valid and physically what they claim, bad files are named
precisely, and `probefield scenes` shows, validates and prints the schema."""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
from pathlib import Path

import pytest
import yaml

import probefield.scenes.schema as schema_module
from probefield.scenes import Scene, SceneError, builtin_scene_names, load_scene
from probefield.scenes.schema import Box, CategoricalProperty, Cloth, Cylinder, SceneObject
from probefield_spectro.materials import MATERIALS

G = 9.81
BUILTINS = {
    "laundry-pile", "material-objects", "push-cylinders", "push-heavy-box", "rigidity-mix",
    "tiny-test",
}
DOCS = Path(__file__).resolve().parents[2] / "docs" / "scenes.md"


def scene(name: str) -> Scene:
    return load_scene(name).scene


def footprint_radius(obj: SceneObject) -> float:
    """Radius of a circle around the object's footprint on the table (upright shapes)."""
    if isinstance(obj.shape, Box):
        return math.hypot(obj.shape.size[0], obj.shape.size[1]) / 2
    if isinstance(obj.shape, Cylinder):
        return obj.shape.radius
    raise AssertionError(f"{obj.name}: not an upright box or cylinder")


def height(obj: SceneObject) -> float:
    return obj.shape.size[2] if isinstance(obj.shape, Box) else obj.shape.height


def horizontal_distance(a: SceneObject, b: SceneObject) -> float:
    return math.dist(a.pose.position[:2], b.pose.position[:2])


def stiffness_class(obj: SceneObject, prop: CategoricalProperty) -> str:
    stiffness = obj.physics.stiffness_n_per_m
    if stiffness is None:
        return prop.classes[-1]
    return prop.classes[1 + sum(stiffness >= t for t in prop.thresholds_n_per_m)]


# --- every built-in scene ------------------------------------------------------------------


def test_the_six_builtin_scenes_are_packaged():
    assert set(builtin_scene_names()) == BUILTINS


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_scene_loads_and_describes_itself(name):
    loaded = load_scene(name)
    assert loaded.scene.name == name and loaded.source.name == f"{name}.yaml"
    assert loaded.scene.description and "\n" not in loaded.scene.description
    assert loaded.scene.properties, "every built-in scene maps at least one property"


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_properties_match_the_builtin_modes(name):
    for prop_name, prop in scene(name).properties.items():
        if prop_name == "rigidity":
            assert prop.source == "stiffness" and prop.classes == ["table", "soft", "rigid"]
            assert prop.thresholds_n_per_m == [1000]
        elif prop_name == "material":
            assert prop.source == "material" and prop.classes == list(MATERIALS)
        elif prop_name == "stiction":
            assert prop.kind == "continuous" and prop.source == "stiction" and prop.unit == "N"
        else:
            raise AssertionError(f"{name}: property {prop_name!r} has no built-in mode")


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_objects_rest_on_the_table_within_reach(name):
    objects = scene(name).objects
    for obj in objects:
        x, y, z = obj.pose.position
        assert 0.35 <= x <= 0.7 and -0.25 <= y <= 0.25, obj.name
        if isinstance(obj.shape, Cloth):
            assert 0 < z < 0.2, f"{obj.name}: a cloth is dropped from just above the table"
            continue
        assert obj.pose.euler_deg[:2] == (0, 0), f"{obj.name}: upright, turned about z only"
        assert z == pytest.approx(height(obj) / 2), f"{obj.name}: centre at half height"
    solids = [o for o in objects if not isinstance(o.shape, Cloth)]
    for a, b in itertools.combinations(solids, 2):
        gap = horizontal_distance(a, b) - footprint_radius(a) - footprint_radius(b)
        assert gap > 0.01, f"{a.name} and {b.name} overlap"


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_views_look_down_from_above_the_table(name):
    views = scene(name).views
    assert 2 <= len(views) <= 4
    for view in views:
        x, y, z = view.position
        assert 0.3 <= z <= 0.8 and -0.1 <= x <= 1.0 and abs(y) <= 0.5


# --- what each built-in scene is for -------------------------------------------------------


def test_material_objects_colour_and_shape_follow_material():
    objects = scene("material-objects").objects
    assert len(objects) >= 5
    assert {"wood", "metal", "plastic", "ceramic", "cardboard"} <= {o.material for o in objects}
    for a, b in itertools.combinations(objects, 2):
        same_colour = a.appearance.color == b.appearance.color
        assert same_colour == (a.material == b.material), (a.name, b.name)
    rigidity = scene("material-objects").properties["rigidity"]
    assert {stiffness_class(o, rigidity) for o in objects} == {"rigid"}


def test_laundry_pile_colour_does_not_follow_material():
    objects = scene("laundry-pile").objects
    assert len(objects) == 3 and all(isinstance(o.shape, Cloth) for o in objects)
    assert all(o.shape.grid == (12, 12) for o in objects)
    assert {o.material for o in objects} == {"wool", "cotton", "synthetic"}
    shared = [
        (a, b) for a, b in itertools.combinations(objects, 2)
        if a.appearance.color == b.appearance.color and a.material != b.material
    ]
    assert shared, "two different materials share a colour"
    striped = [o for o in objects if getattr(o.appearance.texture, "kind", "") == "stripes"]
    assert len(striped) == 1
    assert striped[0].appearance.texture.color2 != striped[0].appearance.color


def test_laundry_pile_cloths_are_dropped_into_an_overlapping_pile():
    objects = scene("laundry-pile").objects
    assert len({o.pose.position[2] for o in objects}) == 3, "different drop heights"
    for a, b in itertools.combinations(objects, 2):
        assert horizontal_distance(a, b) < min(min(a.shape.size), min(b.shape.size)) / 2


def test_rigidity_mix_soft_and_rigid_objects_look_alike():
    rigidity_mix = scene("rigidity-mix")
    prop = rigidity_mix.properties["rigidity"]
    soft = [o for o in rigidity_mix.objects if stiffness_class(o, prop) == "soft"]
    rigid = [o for o in rigidity_mix.objects if stiffness_class(o, prop) == "rigid"]
    assert len(soft) == 3 and len(rigid) == 3
    assert all(200 <= o.physics.stiffness_n_per_m <= 600 < 1000 for o in soft)
    assert all(o.physics.stiffness_n_per_m is None for o in rigid)
    assert {o.appearance.color for o in soft} == {o.appearance.color for o in rigid}
    assert {o.shape.kind for o in soft} == {o.shape.kind for o in rigid} == {"box", "cylinder"}


def test_rigidity_mix_tops_are_flat_and_big_enough_to_poke():
    for obj in scene("rigidity-mix").objects:
        if isinstance(obj.shape, Box):
            assert min(obj.shape.size[:2]) >= 0.06, obj.name
        else:
            assert isinstance(obj.shape, Cylinder)
            assert obj.shape.radius * math.sqrt(2) >= 0.06, f"{obj.name}: 6x6 cm square fits"


def test_push_cylinders_stiction_is_one_three_and_a_fifth_newton():
    objects = scene("push-cylinders").objects
    assert [o.physics.mass_kg for o in objects] == [0.5, 1.5, 0.1]
    for obj, expected in zip(objects, (1.0, 3.0, 0.2), strict=True):
        assert obj.physics.friction * obj.physics.mass_kg * G == pytest.approx(expected, rel=0.02)
        assert 0.035 <= obj.shape.radius <= 0.04 and 0.08 <= obj.shape.height <= 0.12
        assert not obj.physics.fixed and not obj.physics.point_masses
    for a, b in itertools.combinations(objects, 2):
        assert horizontal_distance(a, b) >= 0.15


def test_push_heavy_box_carries_its_weight_near_one_end():
    (box,) = scene("push-heavy-box").objects
    assert isinstance(box.shape, Box) and box.physics.mass_kg == pytest.approx(0.3)
    assert box.physics.friction == pytest.approx(0.2, abs=0.05)
    (weight,) = box.physics.point_masses
    assert weight.mass_kg == pytest.approx(5.0)
    long_axis = max(range(2), key=lambda i: box.shape.size[i])
    half = [s / 2 for s in box.shape.size]
    assert all(abs(p) < h for p, h in zip(weight.position, half, strict=True)), "inside the box"
    assert abs(weight.position[long_axis]) >= 0.6 * half[long_axis], "near one end"
    total = box.physics.mass_kg + weight.mass_kg
    assert box.physics.friction * total * G == pytest.approx(10.4, rel=0.02)


def test_tiny_test_is_small_and_fast():
    tiny = scene("tiny-test")
    assert (tiny.camera.width, tiny.camera.height) == (160, 120)
    assert tiny.camera.fx == tiny.camera.fy == pytest.approx(615 / 4, rel=0.01)
    assert set(tiny.properties) == {"rigidity", "material"}
    prop = tiny.properties["rigidity"]
    by_class = {stiffness_class(o, prop): o for o in tiny.objects}
    assert len(tiny.objects) == 2 and set(by_class) == {"soft", "rigid"}
    assert by_class["soft"].physics.stiffness_n_per_m == 300
    assert {o.material for o in tiny.objects} == {"wood", "metal"}


# --- malformed scene files -----------------------------------------------------------------

BASE = {
    "name": "demo",
    "properties": {
        "material": {"kind": "categorical", "source": "material",
                     "classes": ["table", "wood", "metal"]},
    },
    "objects": [
        {"name": "a", "material": "wood", "shape": {"kind": "box", "size": [0.1, 0.1, 0.1]},
         "pose": {"position": [0.5, 0.0, 0.05]}},
        {"name": "b", "material": "metal", "shape": {"kind": "box", "size": [0.1, 0.1, 0.1]},
         "pose": {"position": [0.5, 0.2, 0.05]}, "physics": {"mass_kg": 0.2}},
        {"name": "c", "material": "metal",
         "shape": {"kind": "cylinder", "radius": 0.03, "height": 0.1},
         "pose": {"position": [0.5, -0.2, 0.05]}},
    ],
}


def write_scene(tmp_path: Path, change=None, name: str = "bad.yaml") -> Path:
    data = copy.deepcopy(BASE)
    if change is not None:
        change(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_base_of_the_malformed_cases_is_valid(tmp_path):
    assert len(load_scene(write_scene(tmp_path, name="good.yaml")).scene.objects) == 3


def _obj(index: int, **fields):
    return lambda data: data["objects"][index].update(fields)


def _physics(index: int, **fields):
    return lambda data: data["objects"][index].setdefault("physics", {}).update(fields)


@pytest.mark.parametrize(
    ("change", "where", "what"),
    [
        (_obj(0, colour="red"), "objects.0.colour", "Extra inputs are not permitted"),
        (_physics(1, mass_kg="heavy"), "objects.1.physics.mass_kg", "valid number"),
        (_physics(1, mass_kg=-1), "objects.1.physics.mass_kg", "greater than 0"),
        (_obj(0, shape={"kind": "mesh", "file": "cup.stl"}), "objects.0.shape.file",
         "mesh file 'cup.stl' not found"),
        (_obj(2, material="glass"), "objects.2.material", "'glass' (object 'c') is not a class"),
        (_obj(0, shape={"kind": "box", "size": [0.1, -0.1, 0.1]}), "objects.0.shape.size",
         "must all be positive"),
        (_obj(0, shape={"kind": "cube", "size": [0.1, 0.1, 0.1]}), "objects.0.shape",
         "Input tag 'cube'"),
        (lambda d: d["objects"][0].pop("pose"), "objects.0.pose", "Field required"),
        (lambda d: d["properties"]["material"].update(colour=1), "properties.material.colour",
         "Extra inputs are not permitted"),
    ],
    ids=["unknown-key", "wrong-type", "negative-mass", "missing-mesh", "class-not-in-labels",
         "bad-size", "unknown-shape", "missing-pose", "unknown-property-key"],
)
def test_malformed_scene_names_file_and_yaml_path(tmp_path, change, where, what):
    path = write_scene(tmp_path, change)
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: {where}: "), message
    assert what in message


def test_duplicate_object_names_are_refused(tmp_path):
    path = write_scene(tmp_path, _obj(2, name="a"))
    with pytest.raises(SceneError, match=r"bad\.yaml: object names must be unique.*\['a'\]"):
        load_scene(path)


def test_mesh_files_resolve_next_to_the_scene_file(tmp_path):
    (tmp_path / "cup.stl").write_text("solid cup\nendsolid cup\n")
    loaded = load_scene(write_scene(tmp_path, _obj(0, shape={"kind": "mesh", "file": "cup.stl"})))
    assert loaded.mesh_path(loaded.scene.objects[0].shape) == (tmp_path / "cup.stl").resolve()


def test_unknown_scene_name_lists_the_builtins():
    with pytest.raises(SceneError) as caught:
        load_scene("no-such-scene")
    assert "unknown scene 'no-such-scene'" in str(caught.value)
    assert all(name in str(caught.value) for name in BUILTINS)


# --- the CLI ---------------------------------------------------------------------------------


def test_cli_lists_the_builtin_scenes(run_cli):
    result = run_cli("scenes", "list", "--json")
    assert result.code == 0, result.stderr
    listed = {s["name"]: s for s in result.json()}
    assert set(listed) == BUILTINS
    assert listed["tiny-test"]["objects"] == 2
    assert listed["tiny-test"]["properties"] == ["rigidity", "material"]
    assert all(s["description"] and s["error"] is None for s in listed.values())
    table = run_cli("scenes", "list")
    assert table.code == 0 and all(name in table.stdout for name in BUILTINS)


def test_cli_shows_a_scene_objects_and_physics(run_cli):
    shown = run_cli("scenes", "show", "tiny-test")
    assert shown.code == 0, shown.stderr
    for text in ("soft-box", "rigid-box", "300 N/m", "rigid", "wood", "metal", "160x120",
                 "rigidity: categorical from stiffness"):
        assert text in shown.stdout, text
    data = run_cli("scenes", "show", "tiny-test", "--json").json()
    assert data["name"] == "tiny-test" and data["file"].endswith("tiny-test.yaml")
    assert data["objects"][0]["physics"]["stiffness_n_per_m"] == 300


def test_cli_shows_a_scene_file_by_path(run_cli, tmp_path):
    result = run_cli("scenes", "show", str(write_scene(tmp_path, name="good.yaml")))
    assert result.code == 0, result.stderr
    assert "demo" in result.stdout and "cylinder r 0.03 h 0.1" in result.stdout


def test_cli_prints_the_json_schema(run_cli):
    result = run_cli("scenes", "schema")
    assert result.code == 0, result.stderr
    schema = json.loads(result.stdout)
    assert "objects" in schema["properties"] and "objects" in schema["required"]


def test_cli_validates_a_good_file(run_cli, tmp_path):
    path = write_scene(tmp_path, name="good.yaml")
    result = run_cli("scenes", "validate", str(path))
    assert result.code == 0 and result.stdout.strip() == f"{path}: ok (scene)"


def test_cli_validate_names_file_and_field_and_exits_2(run_cli, tmp_path):
    path = write_scene(tmp_path, _physics(1, mass_kg=-1))
    result = run_cli("scenes", "validate", str(path))
    assert result.code == 2
    assert f"{path}: objects.1.physics.mass_kg" in result.stderr
    assert "Traceback" not in result.stderr


def test_cli_validate_reports_every_problem_between_fields_one_line_each(run_cli, tmp_path):
    def three_problems(data):
        data["objects"][0]["material"] = "glass"  # not a class of `material`
        data["objects"][2]["material"] = "stone"  # nor this
        data["objects"][1]["name"] = "a"  # a repeated name

    path = write_scene(tmp_path, three_problems)
    result = run_cli("scenes", "validate", str(path))
    assert result.code == 2 and "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith(str(path))]
    assert len(lines) == 3, result.stderr
    assert any("objects.0.material: 'glass'" in line for line in lines)
    assert any("objects.2.material: 'stone'" in line for line in lines)
    assert any("unique" in line for line in lines)


def test_cli_unknown_scene_exits_2_listing_builtins(run_cli):
    result = run_cli("scenes", "show", "no-such-scene")
    assert result.code == 2
    assert "unknown scene 'no-such-scene'" in result.stderr
    assert all(name in result.stderr for name in BUILTINS)


# --- the documentation ---------------------------------------------------------------------


def schema_models() -> dict[str, type]:
    """Scene and every model its JSON Schema refers to, by class name."""
    names = ["Scene", *Scene.model_json_schema()["$defs"]]
    return {name: getattr(schema_module, name) for name in names}


def test_every_schema_field_is_documented():
    text = DOCS.read_text()
    missing = [
        f"{model_name}.{field}"
        for model_name, model in schema_models().items()
        for field in model.model_fields
        if f"`{field}`" not in text
    ]
    assert not missing, f"docs/scenes.md lacks {missing}"


def test_the_annotated_example_in_the_docs_is_a_valid_scene(tmp_path):
    blocks = re.findall(r"```yaml\n(.*?)```", DOCS.read_text(), flags=re.DOTALL)
    assert blocks, "docs/scenes.md has a ```yaml example"
    path = tmp_path / "example.yaml"
    path.write_text(blocks[0])
    assert load_scene(path).scene.objects

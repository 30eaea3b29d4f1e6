"""One loader for every config file: each problem named by file and YAML path, paths resolved
next to the file that wrote them, and the kind of a file told by its fields."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from probefield.config import (
    ConfigError,
    ConfigPath,
    detect_kind,
    load_referenced,
    load_yaml_model,
    read_yaml,
    validate_model,
)
from probefield.experiment.run_config import RunConfigError
from probefield.robot.franka.config import RealConfigError
from probefield.scenes.loading import SceneError


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Circle(_Strict):
    kind: Literal["circle"] = "circle"
    radius: float = Field(gt=0)


class Square(_Strict):
    kind: Literal["square"] = "square"
    side: float = Field(gt=0)


class Drawing(_Strict):
    name: str
    shapes: list[Annotated[Circle | Square, Field(discriminator="kind")]] = []
    colour: int | str = 0
    texture: ConfigPath | None = None


class Sheet(_Strict):
    drawing: Drawing

    @field_validator("drawing", mode="before")
    @classmethod
    def _from_file(cls, value: object, info: ValidationInfo) -> object:
        return load_referenced(value, Drawing, info) if isinstance(value, str) else value


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_every_problem_is_listed_with_the_file_and_the_path_as_written(tmp_path):
    bad = _write(tmp_path / "drawing.yaml", "name: d\nshapes:\n  - {kind: circle, radius: -1}\n"
                 "  - {kind: square, side: 1, colour: 3}\ncolour: [1]\nsurprise: 1\n")
    with pytest.raises(ConfigError) as caught:
        load_yaml_model(bad, Drawing)
    lines = str(caught.value).splitlines()
    assert f"{bad}: shapes.0.radius: Input should be greater than 0" in lines
    assert f"{bad}: shapes.1.colour: Extra inputs are not permitted" in lines
    assert f"{bad}: surprise: Extra inputs are not permitted" in lines
    # a plain union's member types are no keys of the file: colour, not colour.int
    assert any(line.startswith(f"{bad}: colour: ") for line in lines), lines
    assert all(line.startswith(f"{bad}: ") for line in lines)


def test_unreadable_files_name_the_file_and_say_why(tmp_path):
    with pytest.raises(ConfigError, match=r"missing\.yaml: cannot read: no such file"):
        read_yaml(tmp_path / "missing.yaml")
    broken = _write(tmp_path / "broken.yaml", "name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: not valid YAML"):
        read_yaml(broken)
    listing = _write(tmp_path / "list.yaml", "- a\n- b\n")
    with pytest.raises(ConfigError, match=r"list\.yaml: the top level must be a mapping"):
        read_yaml(listing)
    empty = _write(tmp_path / "empty.yaml", "")
    assert read_yaml(empty, allow_empty=True) == {}
    with pytest.raises(ConfigError, match=r"empty\.yaml: the top level must be a mapping"):
        read_yaml(empty)


def test_relative_paths_are_meant_from_the_file_that_wrote_them(tmp_path, monkeypatch):
    (tmp_path / "lab").mkdir()
    path = _write(tmp_path / "lab" / "drawing.yaml", "name: d\ntexture: wood.png\n")
    assert load_yaml_model(path, Drawing).texture == (tmp_path / "lab" / "wood.png").resolve()
    monkeypatch.chdir(tmp_path)  # typed on a command line: from the working directory
    typed = validate_model(Drawing, {"name": "d", "texture": "wood.png"}, source="flags")
    assert typed.texture == (tmp_path / "wood.png").resolve()


def test_a_file_named_in_another_reports_its_own_problems(tmp_path):
    (tmp_path / "parts").mkdir()
    inner = _write(tmp_path / "parts" / "drawing.yaml", "name: d\nshapes: [{kind: circle}]\n")
    outer = _write(tmp_path / "sheet.yaml", "drawing: parts/drawing.yaml\n")
    with pytest.raises(ConfigError) as caught:
        load_yaml_model(outer, Sheet)
    assert str(caught.value) == f"{inner.resolve()}: shapes.0.radius: Field required"
    _write(inner, "name: d\ntexture: wood.png\n")  # its paths are meant from its own folder
    sheet = load_yaml_model(outer, Sheet)
    assert sheet.drawing.texture == (tmp_path / "parts" / "wood.png").resolve()


def test_the_kind_of_a_file_is_told_by_its_fields():
    assert detect_kind({"name": "s", "objects": []}) == "scene"
    assert detect_kind({"robot_host": "x", "workspace": {}}) == "cell"
    assert detect_kind({"scene": "tiny-test", "interactions": 3}) == "run"
    assert detect_kind({}) == "run"


def test_each_loaders_own_error_is_a_config_error():
    for error in (SceneError, RunConfigError, RealConfigError):
        assert issubclass(error, ConfigError) and issubclass(error, ValueError)

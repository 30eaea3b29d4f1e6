"""Reading scene files from any path or from the packaged built-ins by name."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from probefield.config.errors import ConfigError
from probefield.config.loading import load_yaml_model
from probefield.config.paths import resolve_path
from probefield.scenes.schema import MeshShape, Scene

BUILTIN_PACKAGE = "probefield.scenes.builtin"


class SceneError(ConfigError):
    """A scene cannot be used; the message names the file, the YAML path and the problem."""


@dataclass(frozen=True)
class LoadedScene:
    """A validated scene and the directory its relative paths (meshes) resolve against."""

    scene: Scene
    source: Path

    @property
    def base_dir(self) -> Path:
        return self.source.parent

    def mesh_path(self, shape: MeshShape) -> Path:
        return resolve_path(shape.file, self.base_dir)

    def robot_description(self) -> Path | None:
        """The arm's URDF, or None for the packaged one."""
        desc = self.scene.robot.description
        return None if desc is None else resolve_path(desc, self.base_dir)


def builtin_scene_names() -> list[str]:
    root = resources.files(BUILTIN_PACKAGE)
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


def _locate(name_or_path: str | Path) -> Path:
    from probefield.scenes import generated

    if generated.is_generated(name_or_path):
        try:
            return generated.materialise(str(name_or_path))
        except ValueError as exc:
            raise SceneError(f"{exc}; families: {', '.join(generated.FAMILIES)}") from None
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        if not candidate.exists():
            raise SceneError(f"{candidate}: no such scene file")
        return candidate
    names = builtin_scene_names()
    if str(name_or_path) not in names:
        raise SceneError(
            f"unknown scene {str(name_or_path)!r}; built-in scenes: {', '.join(names)} "
            "(or give a path to a .yaml file, or gen:FAMILY:N for a generated one)"
        )
    return Path(str(resources.files(BUILTIN_PACKAGE) / f"{name_or_path}.yaml"))


def load_scene(name_or_path: str | Path) -> LoadedScene:
    """Load and validate a scene; every problem raises SceneError naming file and field."""
    path = _locate(name_or_path)
    scene = load_yaml_model(path, Scene, error=SceneError)
    loaded = LoadedScene(scene, path.resolve())
    for index, obj in enumerate(scene.objects):
        if isinstance(obj.shape, MeshShape) and not loaded.mesh_path(obj.shape).exists():
            raise SceneError(
                f"{path}: objects.{index}.shape.file: mesh file {obj.shape.file!r} not found "
                f"(looked for {loaded.mesh_path(obj.shape)})"
            )
    urdf = loaded.robot_description()
    if urdf is not None and not urdf.exists():
        raise SceneError(f"{path}: robot.description: URDF {urdf} not found")
    return loaded

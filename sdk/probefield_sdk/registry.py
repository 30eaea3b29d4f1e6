"""Registering plugins one at a time, so a broken one never takes the host down.

Each plugin goes through the stages entry_point -> import -> register -> manifest ->
api_version -> references; the first stage that fails is recorded with the error and a
suggested fix, everything the plugin registered so far is rolled back, and loading goes on
with the next plugin. `strict=True` re-raises instead (CI, the test kit).

The host (probefield's core) decides *which* plugins to load; this module decides what
loading one means. It lives in the SDK so that mode authors' tests use exactly the same
mechanism in isolation.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Literal, Protocol

import pluggy
from pydantic import BaseModel, ValidationError

from probefield_sdk import hookspecs
from probefield_sdk.errors import validation_problems
from probefield_sdk.manifest import API_VERSION, ModeManifest, api_compatible, parse_api_version
from probefield_sdk.references import module_exists, resolve_reference, split_reference

log = logging.getLogger(__name__)

PluginStatus = Literal["ok", "disabled", "incompatible", "failed", "conflict"]
BROKEN: tuple[str, ...] = ("incompatible", "failed", "conflict")
PART_KINDS = ("sensor", "primitive")


class PluginLoadError(RuntimeError):
    """Raised in strict mode; the message names the plugin, stage and fix."""


class UnknownMode(LookupError):
    """No usable mode has this id; the message lists the ones that exist."""


class EntryPointLike(Protocol):
    name: str
    value: str

    def load(self) -> Any: ...


@dataclass
class PluginRecord:
    """What happened to one plugin, as `probefield plugins` and `doctor` show it."""

    name: str
    distribution: str | None = None
    version: str | None = None
    status: PluginStatus = "ok"
    stage: str | None = None
    error: str | None = None
    fix: str | None = None
    load_s: float = 0.0
    modes: list[str] = field(default_factory=list)
    parts: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class ModeEntry:
    """One registration of a mode id by one plugin."""

    manifest: ModeManifest
    plugin: str
    distribution: str | None
    status: Literal["ok", "conflict", "shadowed", "failed"] = "ok"
    error: str | None = None


@dataclass
class _SharedPart:
    kind: str
    name: str
    reference: str
    description: str
    plugin: str


class _Stage(Exception):
    def __init__(self, stage: str, message: str, status: PluginStatus = "failed") -> None:
        super().__init__(message)
        self.stage = stage
        self.status = status


def _fix_for(stage: str, name: str, detail: str = "") -> str:
    fixes = {
        "entry_point": "the package's 'probefield.modes' entry point points nowhere; fix its "
        "pyproject.toml (value 'module:attribute') and reinstall it",
        "import": f"the plugin raised while importing; reinstall or upgrade it, or disable it "
        f"with: probefield plugins disable {name}",
        "register": "the plugin's hook implementations do not match the SDK hookspecs; "
        "upgrade the plugin",
        "manifest": "fix the manifest fields named in the error (see docs/sdk.md)",
        "api_version": detail,
        "references": "a part reference points to a module that is not installed; fix the "
        "reference in the manifest or install the package that provides it",
        "conflict": detail,
    }
    return fixes.get(stage, "")


class ModeRegistry:
    """The modes and shared parts that loaded plugins registered, with their provenance."""

    def __init__(
        self,
        *,
        host_api: str = API_VERSION,
        strict: bool = False,
        preferred: Mapping[str, str] | None = None,
    ) -> None:
        self.host_api = host_api
        self.strict = strict
        self.preferred = dict(preferred or {})
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.plugins: dict[str, PluginRecord] = {}
        self._entries: list[ModeEntry] = []
        self._parts: list[_SharedPart] = []
        self._resolved: dict[str, Any] = {}
        #: Plugins that are the host's own parts (`add_plugin(host=True)`).
        self._host: set[str] = set()

    # -- loading -----------------------------------------------------------------------

    def load_entry_point(
        self, entry_point: EntryPointLike, *, distribution: str | None = None,
        version: str | None = None,
    ) -> PluginRecord:
        """Import one entry point and register the plugin it names."""
        start = time.perf_counter()
        try:
            plugin = entry_point.load()
        except Exception as exc:
            stage, message = "import", f"{type(exc).__name__}: {exc}"
            module = entry_point.value.partition(":")[0]
            if isinstance(exc, AttributeError) or (
                isinstance(exc, ModuleNotFoundError) and exc.name == module
            ):
                stage = "entry_point"
            elif isinstance(exc, ValidationError):
                # a manifest built while the plugin's module imports: its fields are wrong,
                # which reinstalling would not fix
                stage = "manifest"
                message = f"{exc.title} built on import: {validation_problems(exc)}"
            return self._fail(
                PluginRecord(entry_point.name, distribution, version),
                _Stage(stage, message),
                start,
                cause=exc,
            )
        return self.add_plugin(
            entry_point.name, plugin, distribution=distribution, version=version,
            _started=start,
        )

    def add_plugin(
        self, name: str, plugin: object, *, distribution: str | None = None,
        version: str | None = None, _started: float | None = None, host: bool = False,
    ) -> PluginRecord:
        """Register an imported plugin object (a module or any object with hookimpls).

        `host`: the plugin is the host's own built-ins, registered through the same hooks;
        a plugin that shares one of its part names is the one in conflict, so a third
        party cannot take a built-in away from every run."""
        if host:
            self._host.add(name)
        start = time.perf_counter() if _started is None else _started
        record = PluginRecord(name, distribution, version)
        if name in self.plugins:
            return self._fail(
                record, _Stage("register", f"a plugin named {name!r} is already loaded"), start
            )
        pending_modes: list[ModeManifest] = []
        pending_parts: list[_SharedPart] = []
        try:
            try:
                self.pm.register(plugin, name=name)
            except Exception as exc:
                raise _Stage("register", f"{type(exc).__name__}: {exc}") from exc
            self._call_hooks(plugin, name, pending_modes, pending_parts)
            for manifest in pending_modes:
                self._check_references(manifest)
        except _Stage as failure:
            if self.pm.is_registered(plugin):
                self.pm.unregister(plugin)
            return self._fail(record, failure, start, cause=failure.__cause__)
        record.modes = [m.id for m in pending_modes]
        record.parts = [f"{p.kind}:{p.name}" for p in pending_parts]
        record.load_s = time.perf_counter() - start
        self.plugins[name] = record
        self._entries += [ModeEntry(m, name, distribution) for m in pending_modes]
        self._parts += pending_parts
        self._refresh()
        log.debug("plugin %s loaded in %.3f s: %s", name, record.load_s, record.modes)
        return record

    def add_disabled(
        self, name: str, *, distribution: str | None = None, version: str | None = None,
        why: str = "disabled by configuration",
    ) -> PluginRecord:
        """Record a plugin the host chose not to load, so listings still show it."""
        record = PluginRecord(name, distribution, version, status="disabled", error=why)
        self.plugins[name] = record
        return record

    def _call_hooks(
        self, plugin: object, name: str, modes: list[ModeManifest], parts: list[_SharedPart]
    ) -> None:
        def register_mode(manifest: Any) -> None:
            modes.append(self._validate_manifest(manifest))

        def part_registrar(kind: str) -> Any:
            def register(part_name: str, reference: str, description: str = "") -> None:
                try:
                    split_reference(reference)
                except ValueError as exc:
                    raise _Stage("manifest", f"shared {kind} {part_name!r}: {exc}") from exc
                parts.append(_SharedPart(kind, part_name, reference, description, name))

            return register

        callbacks = {
            "register_modes": register_mode,
            "register_sensors": part_registrar("sensor"),
            "register_primitives": part_registrar("primitive"),
            "register_simulated_sensors": part_registrar("simulated_sensor"),
            "register_strategies": part_registrar("strategy"),
            "register_commands": part_registrar("command"),
        }
        for hook_name, callback in callbacks.items():
            for impl in getattr(self.pm.hook, hook_name).get_hookimpls():
                if impl.plugin is not plugin:
                    continue
                try:
                    impl.function(register=callback)
                except _Stage:
                    raise
                except Exception as exc:
                    raise _Stage(
                        "register", f"{hook_name} raised {type(exc).__name__}: {exc}"
                    ) from exc

    def _validate_manifest(self, manifest: Any) -> ModeManifest:
        data = manifest.model_dump() if isinstance(manifest, BaseModel) else manifest
        if not isinstance(data, Mapping):
            raise _Stage("manifest", f"register() needs a ModeManifest or a mapping, got {data!r}")
        mode_id = data.get("id", "?")
        requested = data.get("api_version")
        if isinstance(requested, str):
            try:
                compatible = api_compatible(requested, self.host_api)
            except ValueError:
                compatible = True  # malformed: let validation name the field
            if not compatible:
                major, minor = parse_api_version(self.host_api)
                raise _Stage(
                    "api_version",
                    f"mode {mode_id!r} targets SDK api {requested}; this probefield accepts "
                    f"{major}.0 to {major}.{minor}",
                    status="incompatible",
                )
        try:
            return ModeManifest.model_validate(dict(data))
        except ValidationError as exc:
            problems = validation_problems(exc, top="manifest")
            raise _Stage("manifest", f"mode {mode_id!r} manifest invalid: {problems}") from exc

    def _check_references(self, manifest: ModeManifest) -> None:
        for role, reference in manifest.references().items():
            if ":" not in reference:
                continue  # a shared part name, checked once all plugins are loaded
            module = split_reference(reference)[0]
            if not module_exists(module):
                raise _Stage(
                    "references",
                    f"mode {manifest.id!r}: {role} {reference!r}: module {module!r} not found",
                )

    def _fail(
        self, record: PluginRecord, failure: _Stage, start: float,
        cause: BaseException | None = None,
    ) -> PluginRecord:
        record.status = failure.status
        record.stage = failure.stage
        record.error = str(failure)
        detail = ""
        if failure.stage == "api_version":
            detail = (
                f"install a version of {record.distribution or record.name} built for SDK api "
                f"{self.host_api}, or upgrade probefield"
            )
        record.fix = _fix_for(failure.stage, record.name, detail)
        record.load_s = time.perf_counter() - start
        self.plugins[record.name] = record
        log.info("plugin %s %s at %s: %s", record.name, record.status, record.stage, record.error)
        if self.strict:
            raise PluginLoadError(
                f"plugin {record.name!r} {record.status} at stage {record.stage}: {record.error}"
                f" -- {record.fix}"
            ) from cause
        return record

    # -- conflicts and shared names ----------------------------------------------------

    def _refresh(self) -> None:
        by_id: dict[str, list[ModeEntry]] = {}
        for entry in self._entries:
            by_id.setdefault(entry.manifest.id, []).append(entry)
        conflicted: dict[str, str] = {}
        for mode_id, entries in by_id.items():
            providers = [e.plugin for e in entries]
            chosen = self.preferred.get(mode_id)
            for entry in entries:
                entry.status, entry.error = "ok", None
                if len(entries) == 1:
                    continue
                if chosen in providers:
                    if entry.plugin != chosen:
                        entry.status = "shadowed"
                        entry.error = f"{chosen} is preferred for mode {mode_id!r}"
                    continue
                entry.status = "conflict"
                entry.error = f"mode id {mode_id!r} is registered by {', '.join(providers)}"
                conflicted[entry.plugin] = (
                    f"pick one with: probefield plugins prefer {mode_id} PLUGIN "
                    f"(one of {', '.join(providers)}), or disable the others"
                )
        names: dict[tuple[str, str], list[str]] = {}
        for part in self._parts:
            names.setdefault((part.kind, part.name), []).append(part.plugin)
        for (kind, part_name), owners in names.items():
            if len(owners) > 1:
                builtin = [o for o in owners if o in self._host]
                for owner in owners:
                    if builtin and owner not in builtin:
                        conflicted[owner] = (
                            f"shared {kind} {part_name!r} is a built-in of the host "
                            f"({builtin[0]}); rename the plugin's {kind}"
                        )
                    elif not builtin:
                        conflicted[owner] = (
                            f"shared {kind} {part_name!r} is registered by "
                            f"{', '.join(owners)}; disable one of them"
                        )
        problems = dict(conflicted)
        for entry in self._entries:
            for kind in PART_KINDS:
                ref = getattr(entry.manifest, kind)
                if ":" not in ref and (kind, ref) not in names and entry.status == "ok":
                    entry.status = "failed"
                    entry.error = f"{kind} {ref!r} is not shared by any loaded plugin"
                    problems.setdefault(
                        entry.plugin,
                        f"install the plugin that shares the {kind} {ref!r}, or reference "
                        "it as 'module:attribute'",
                    )
        for record in self.plugins.values():
            if record.name in problems:
                record.status = "conflict" if record.name in conflicted else "failed"
                record.stage = "conflict" if record.name in conflicted else "references"
                record.fix = problems[record.name]
                record.error = next(
                    (e.error for e in self._entries if e.plugin == record.name and e.error),
                    problems[record.name],
                )
            elif record.status in ("conflict", "failed") and record.stage in (
                "conflict", "references"
            ) and record.modes:
                # resolved since: a preference was set or the shared part arrived
                record.status, record.stage, record.error, record.fix = "ok", None, None, None
        if self.strict and conflicted:
            name, fix = next(iter(conflicted.items()))
            raise PluginLoadError(f"plugin {name!r} conflict: {self.plugins[name].error} -- {fix}")

    # -- queries -----------------------------------------------------------------------

    def entries(self) -> list[ModeEntry]:
        """Every registration, including conflicting and shadowed ones."""
        return list(self._entries)

    def modes(self) -> dict[str, ModeEntry]:
        """The usable modes by id."""
        return {e.manifest.id: e for e in self._entries if e.status == "ok"}

    def broken(self) -> list[PluginRecord]:
        return [r for r in self.plugins.values() if r.status in BROKEN]

    def get(self, mode_id: str) -> ModeEntry:
        usable = self.modes()
        if mode_id in usable:
            return usable[mode_id]
        problems = [e for e in self._entries if e.manifest.id == mode_id]
        if problems:
            raise UnknownMode(f"mode {mode_id!r} is not usable: {problems[0].error}")
        known = ", ".join(sorted(usable)) or "none"
        broken = ", ".join(f"{r.name} ({r.status} at {r.stage})" for r in self.broken())
        hint = (f"; plugins that did not load and may provide it: {broken} (run 'probefield "
                "doctor' for the fixes)") if broken else ""
        raise UnknownMode(f"unknown mode {mode_id!r}; known modes: {known}{hint}")

    def shared_parts(self) -> list[dict[str, str]]:
        return [asdict(p) for p in self._parts]

    def parts_of_kind(self, kind: str) -> dict[str, str]:
        """Name -> reference of the shared parts of one kind, from plugins that loaded."""
        ok = {r.name for r in self.plugins.values() if r.status == "ok"}
        return {p.name: p.reference for p in self._parts if p.kind == kind and p.plugin in ok}

    def simulated_sensors(self) -> dict[str, str]:
        """Capability name -> reference of its simulation model."""
        return self.parts_of_kind("simulated_sensor")

    def resolve(self, reference: str, kind: str) -> Any:
        """Import a part by reference or shared name (cached)."""
        if ":" not in reference:
            owners = [p for p in self._parts if p.kind == kind and p.name == reference]
            if len(owners) != 1:
                raise UnknownMode(f"shared {kind} {reference!r} is not registered exactly once")
            reference = owners[0].reference
        if reference not in self._resolved:
            self._resolved[reference] = resolve_reference(reference)
        return self._resolved[reference]

    def record_list(self) -> Iterable[PluginRecord]:
        return sorted(self.plugins.values(), key=lambda r: r.name)

"""A broken plugin never takes the host down: good modes stay listed, doctor names the bad one."""

from __future__ import annotations

import pytest

BROKEN_CASES = {
    "import_raises": dict(
        source="raise RuntimeError('boom at import')\n", stage="import", words="boom at import"
    ),
    "invalid_manifest": dict(
        source=(
            "from probefield_sdk import hookimpl\n\n"
            "@hookimpl\n"
            "def register_modes(register):\n"
            "    register(dict(api_version='1.0', id='badman', title='x', property='p',\n"
            "                  label_space=dict(kind='categorical', classes=['a', 'b']),\n"
            "                  loss='l1', sensor='m:a', primitive='m:a', feasibility='m:a',\n"
            "                  converter='m:a'))\n"
        ),
        stage="manifest",
        words="does not fit a categorical label space",
    ),
    # the scaffold's layout: the manifest is built when the module imports, with a typo
    "manifest_built_on_import": dict(
        source=(
            "from probefield_sdk import ModeManifest, hookimpl\n\n"
            "MANIFEST = ModeManifest(api_version='1.0', id='typo', title='x', property='p',\n"
            "    label_space=dict(kind='categorical', classes=['a', 'b']), loss='ce',\n"
            "    sensor='m:a', primitive='m:a', feasibility='m:a', converter='m:a',\n"
            "    sesnors='m:a')\n\n"
            "@hookimpl\n"
            "def register_modes(register):\n"
            "    register(MANIFEST)\n"
        ),
        stage="manifest",
        words="sesnors: Extra inputs are not permitted",
    ),
    "future_api": dict(source=None, api="2.0", stage="api_version", words="targets SDK api 2.0"),
}


def _install_case(site, case: str) -> None:
    spec = BROKEN_CASES[case]
    if spec["source"] is None:
        site.add_mode(f"probefield-{case}", case, mode_id=case.replace("_", "-"), api=spec["api"])
    else:
        site.add_plugin(f"probefield-{case}", case, spec["source"])


@pytest.mark.parametrize("case", sorted(BROKEN_CASES))
def test_host_lists_good_modes_and_doctor_names_the_broken_plugin(site, run_cli, case):
    site.add_mode("probefield-goodone", "goodone", mode_id="goodone")
    _install_case(site, case)

    listed = run_cli("modes", "--json")
    assert listed.code == 0, listed.stderr
    assert "goodone" in [m["id"] for m in listed.json()]
    warnings = [line for line in listed.stderr.splitlines() if "WARNING" in line]
    assert len(warnings) == 1 and "probefield doctor" in warnings[0] and case in warnings[0]

    doctor = run_cli("doctor")
    assert doctor.code == 1
    assert case in doctor.stdout
    assert f"stage '{BROKEN_CASES[case]['stage']}'" in doctor.stdout
    assert BROKEN_CASES[case]["words"] in doctor.stdout
    assert "fix:" in doctor.stdout


def test_a_run_of_a_mode_whose_plugin_did_not_load_says_which_plugin_and_where(site, run_cli,
                                                                             tmp_path):
    _install_case(site, "manifest_built_on_import")
    result = run_cli("run", "--quiet", "--scene", "tiny-test", "--mode", "typo",
                     "--out", str(tmp_path / "run"))
    assert result.code == 2 and "Traceback" not in result.stderr
    assert "manifest_built_on_import (failed at manifest)" in result.stderr
    assert "probefield doctor" in result.stderr


def test_entry_point_that_points_nowhere_is_reported(site, run_cli):
    site.add_mode("probefield-goodone", "goodone", mode_id="goodone")
    site.add_plugin("probefield-dangling", "dangling_shim", "", entry_name="dangling",
                    entry_value="no_such_module_anywhere")
    listed = run_cli("modes", "--json")
    assert [m["id"] for m in listed.json() if m["id"] == "goodone"]
    doctor = run_cli("doctor", "--json")
    assert doctor.code == 1
    problem = next(p for p in doctor.json() if p["plugin"] == "dangling")
    assert problem["stage"] == "entry_point"
    assert "no_such_module_anywhere" in problem["error"]
    assert "pyproject.toml" in problem["fix"]


def test_duplicate_mode_ids_are_both_conflicts_and_never_renamed(site, run_cli):
    site.add_mode("probefield-first", "first_plugin", mode_id="twin")
    site.add_mode("probefield-second", "second_plugin", mode_id="twin")
    modes = run_cli("modes", "--json").json()
    twins = [m for m in modes if m["id"].startswith("twin")]
    assert {m["id"] for m in twins} == {"twin"}
    assert sorted(m["status"] for m in twins) == ["conflict", "conflict"]
    assert run_cli("modes", "show", "twin").code == 2

    doctor = run_cli("doctor", "--json")
    assert {p["plugin"] for p in doctor.json() if p["status"] == "conflict"} == {
        "first_plugin", "second_plugin"
    }
    assert all("probefield plugins prefer twin" in p["fix"] for p in doctor.json()
               if p["status"] == "conflict")

    chosen = run_cli("plugins", "prefer", "twin", "second_plugin")
    assert chosen.code == 0, chosen.stderr
    modes = run_cli("modes", "--json").json()
    status = {m["plugin"]: m["status"] for m in modes if m["id"] == "twin"}
    assert status == {"second_plugin": "ok", "first_plugin": "shadowed"}
    assert run_cli("modes", "show", "twin", "--json").json()["plugin"] == "second_plugin"


def test_part_that_fails_to_import_is_caught_by_doctor(site, run_cli):
    site.add_plugin(
        "probefield-lazybad", "lazybad",
        "from probefield_sdk import hookimpl\n\n"
        "@hookimpl\n"
        "def register_modes(register):\n"
        "    register(dict(api_version='1.0', id='lazybad', title='x', property='p',\n"
        "        label_space=dict(kind='continuous', unit='N', minimum=0, maximum=1),\n"
        "        loss='l1', sensor='lazybad:Missing', primitive='lazybad:Missing',\n"
        "        feasibility='lazybad:Missing', converter='lazybad:Missing'))\n",
    )
    assert "lazybad" in [m["id"] for m in run_cli("modes", "--json").json()]
    doctor = run_cli("doctor", "lazybad", "--json")
    assert doctor.code == 1
    [problem] = doctor.json()
    assert problem["stage"] == "parts" and "no attribute 'Missing'" in problem["error"]


def test_strict_switch_reraises(site, run_cli):
    _install_case(site, "import_raises")
    result = run_cli("modes", env={"PROBEFIELD_STRICT_PLUGINS": "1"})
    assert result.code != 0
    assert "PluginLoadError" in result.stderr and "boom at import" in result.stderr

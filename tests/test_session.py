"""The session manifest: the documented example, every validation problem listed at once."""

from __future__ import annotations

import pickle
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from msdata.errors import ManifestError
from msdata.session import load_session, parse_manifest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "session.md"


def _doc_example() -> str:
    text = DOC.read_text(encoding="utf-8")
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert blocks, "docs/session.md has no toml example"
    return max(blocks, key=len)


def _touch_files(data: dict[str, Any], root: Path) -> None:
    for d in data.get("drives", []):
        for key in ("vehicle_imu", "head_orientation", "head_acc"):
            tab = d.get(key)
            if not isinstance(tab, dict):
                continue
            entries = [tab] if "file" in tab else list(tab.values())
            for e in entries:
                p = root / e["file"]
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_text("x")


def _minimal() -> dict[str, Any]:
    return {
        "session": {"name": "s1"},
        "sensors": [
            {"id": "veh", "kind": "vehicle_imu"},
            {"id": "ic3", "kind": "head_orientation", "clock": "xcorr"},
        ],
        "participants": [{"id": "P1"}, {"id": "P2"}],
        "drives": [
            {
                "id": "d1",
                "condition": "mild",
                "runs": [1, 2],
                "driver": "P1",
                "passenger": "P2",
                "vehicle_imu": {"sensor": "veh", "file": "v.txt"},
                "head_orientation": {
                    "driver": {"sensor": "ic3", "file": "h1.txt"},
                    "passenger": {"sensor": "ic3", "file": "h2.txt"},
                },
            }
        ],
    }


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    _touch_files(data, tmp_path)
    lines = _to_toml(data)
    (tmp_path / "session.toml").write_text(lines, encoding="utf-8")
    return tmp_path / "session.toml"


def _to_toml(data: dict[str, Any]) -> str:
    """A tiny TOML writer for the test manifests (inline tables; enough for these tests)."""

    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, int | float):
            return repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        raise TypeError(v)

    out = []
    for k, v in data.items():
        if not isinstance(v, dict | list) or (isinstance(v, list) and v and not isinstance(v[0], dict)):
            out.append(f"{k} = {val(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            out.append(f"[{k}]")
            out += [f"{kk} = {val(x)}" for kk, x in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                out.append(f"[[{k}]]")
                out += [f"{kk} = {val(x)}" for kk, x in item.items()]
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------- the documented example
def test_documented_example_is_valid_and_resolved(tmp_path: Path) -> None:
    text = _doc_example()
    data = tomllib.loads(text)
    _touch_files(data, tmp_path)
    (tmp_path / "session.toml").write_text(text, encoding="utf-8")
    s = load_session(tmp_path)
    assert s.name == "slalom-2018"
    assert s.date == "2018-06-12"
    assert list(s.drives) == ["P01-mild", "P02-hard-run1"]
    d = s.drives["P01-mild"]
    assert d.runs == (1, 2, 3)
    assert d.roles == ("driver", "passenger")
    assert d.vehicle_imu.path == (tmp_path / "raw/P01-mild/mtig.txt").resolve()
    # the per-drive clock override wins over the sensor's xcorr
    assert d.head_acc["passenger"].clock.method == "known"
    assert d.head_acc["passenger"].clock.offset_s == -0.35
    assert d.head_acc["passenger"].clock.drift_ppm == 20.0
    assert d.head_acc["driver"].clock.method == "xcorr"
    assert d.head_acc["driver"].clock.initial == "start"
    assert d.head_acc["driver"].mounting.estimate
    assert d.head_orientation["driver"].reference_frame == "NED"
    assert d.head_orientation["driver"].sensor_axes == "FRD"
    d2 = s.drives["P02-hard-run1"]
    assert d2.segmentation.method == "windows"
    assert [(w.run, w.start_s, w.end_s) for w in d2.segmentation.windows] == [(1, 6.0, 21.5)]
    assert d2.stills == ((0.0, 4.0),)
    assert d2.vehicle_imu.format == "rosbag"  # entry override of the sensor's "xsens"
    assert d2.vehicle_imu.stream == "/vehicle/imu"
    files = s.input_files()
    assert files[0] == s.path
    assert len(files) == 1 + 5 + 1  # manifest, five files of drive 1, one bag shared by drive 2
    # expected metrics rows: 3 runs × 2 roles + 1 run × 2 roles
    assert len(s.runs()) == 8


def test_session_is_picklable(tmp_path: Path) -> None:
    s = load_session(_write(tmp_path, _minimal()))
    s2 = pickle.loads(pickle.dumps(s))
    assert s2.to_dict() == s.to_dict()
    assert s2.drives["d1"].head_orientation["passenger"].path == (tmp_path / "h2.txt").resolve()


def test_mounting_forms_match_scipy(tmp_path: Path) -> None:
    data = _minimal()
    q_wxyz = [0.9238795325, 0.0, 0.3826834324, 0.0]  # 45° about y
    data["sensors"][0]["mounting"] = {"quat_wxyz": q_wxyz}
    data["sensors"][1]["mounting"] = {"euler_deg": [10.0, -20.0, 30.0], "sequence": "ZYX"}
    s = load_session(_write(tmp_path, data))
    m_v = s.sensors["veh"].mounting.rotation()
    m_h = s.sensors["ic3"].mounting.rotation()
    ref_v = Rotation.from_quat(q_wxyz, scalar_first=True)
    ref_h = Rotation.from_euler("ZYX", [10.0, -20.0, 30.0], degrees=True)
    assert (m_v * ref_v.inv()).magnitude() < 1e-9
    assert (m_h * ref_h.inv()).magnitude() < 1e-9
    assert s.sensors["veh"].kind == "vehicle_imu"


def test_the_estimate_mounting_has_one_owner(tmp_path: Path) -> None:
    """``mounting = "estimate"`` is read into :data:`msdata.session.MOUNTING_ESTIMATE`, the one place
    msdata's code spells that word (module docstrings and TOML text aside): the readers of a mounting
    to be estimated (the clocks, the sources, the run metrics, msdata init) import it."""
    import ast

    from msdata.session import MOUNTING_ESTIMATE

    data = _minimal()
    data["sensors"][1]["mounting"] = "estimate"
    m = load_session(_write(tmp_path, data)).sensors["ic3"].mounting
    assert (m.kind, m.spec, m.estimate) == (MOUNTING_ESTIMATE, MOUNTING_ESTIMATE, True)
    spelled = []
    for path in sorted((ROOT / "msdata").rglob("*.py")):
        if path == ROOT / "msdata" / "session" / "model.py":
            continue  # the owner: the constant and the Literal of Mounting.kind
        tree = ast.parse(path.read_text(encoding="utf-8"))
        spelled += [
            f"{path.relative_to(ROOT)}:{node.lineno}"
            for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and node.value == MOUNTING_ESTIMATE
        ]
    assert not spelled, spelled


def test_options_merge_entry_over_sensor(tmp_path: Path) -> None:
    data = _minimal()
    data["sensors"][1]["options"] = {"time_column": "t", "angle_unit": "deg"}
    data["drives"][0]["head_orientation"]["driver"]["options"] = {"angle_unit": "rad"}
    s = load_session(_write(tmp_path, data))
    d = s.drives["d1"]
    assert dict(d.head_orientation["driver"].options) == {"time_column": "t", "angle_unit": "rad"}
    assert dict(d.head_orientation["passenger"].options) == {"time_column": "t", "angle_unit": "deg"}


def test_missing_manifest_and_bad_toml(tmp_path: Path) -> None:
    with pytest.raises(ManifestError, match="not found"):
        load_session(tmp_path)
    (tmp_path / "session.toml").write_text("[session\nname = 1\n")
    with pytest.raises(ManifestError, match="not valid TOML"):
        load_session(tmp_path)


# ---------------------------------------------------------------------- one problem each
def _mut_missing_file(d: dict[str, Any]) -> None:
    d["drives"][0]["vehicle_imu"]["file"] = "nope/missing.txt"


def _mut_unknown_sensor(d: dict[str, Any]) -> None:
    d["drives"][0]["head_orientation"]["driver"]["sensor"] = "ic4"


def _mut_unknown_participant(d: dict[str, Any]) -> None:
    d["drives"][0]["passenger"] = "P3"


def _mut_duplicate_run(d: dict[str, Any]) -> None:
    d2 = dict(d["drives"][0])
    d2["id"] = "d2"
    d2["runs"] = [2, 3]
    d["drives"].append(d2)


def _mut_no_drives(d: dict[str, Any]) -> None:
    d["participants"].append({"id": "P9"})


def _mut_bad_quat(d: dict[str, Any]) -> None:
    d["sensors"][0]["mounting"] = {"quat_wxyz": [1.0, 1.0, 0.0, 0.0]}


def _mut_euler_no_sequence(d: dict[str, Any]) -> None:
    d["sensors"][1]["mounting"] = {"euler_deg": [0.0, 0.0, 90.0]}


def _mut_euler_repeated_axis(d: dict[str, Any]) -> None:
    d["sensors"][1]["mounting"] = {"euler_deg": [0.0, 10.0, 90.0], "sequence": "xxy"}


def _mut_unknown_key(d: dict[str, Any]) -> None:
    d["sensors"][0]["mountng"] = "identity"


def _mut_wrong_kind(d: dict[str, Any]) -> None:
    d["drives"][0]["vehicle_imu"]["sensor"] = "ic3"


def _mut_vehicle_clock(d: dict[str, Any]) -> None:
    d["sensors"][0]["clock"] = "xcorr"


def _mut_same_people(d: dict[str, Any]) -> None:
    d["drives"][0]["passenger"] = "P1"


def _mut_window_run(d: dict[str, Any]) -> None:
    d["drives"][0]["segmentation"] = {
        "windows": [{"run": 1, "start_s": 0.0, "end_s": 5.0}, {"run": 7, "start_s": 6.0, "end_s": 9.0}]
    }


def _mut_passenger_stream_no_passenger(d: dict[str, Any]) -> None:
    del d["drives"][0]["passenger"]


def _mut_bad_clock(d: dict[str, Any]) -> None:
    d["sensors"][1]["clock"] = {"method": "xcor"}


def _mut_duplicate_sensor(d: dict[str, Any]) -> None:
    d["sensors"].append({"id": "veh", "kind": "vehicle_imu"})


def _mut_runs_type(d: dict[str, Any]) -> None:
    d["drives"][0]["runs"] = ["1"]


CASES = [
    (_mut_missing_file, r"file not found: 'nope/missing\.txt'"),
    (_mut_unknown_sensor, r"unknown sensor 'ic4' \(did you mean 'ic3'\?\)"),
    (_mut_unknown_participant, r"drive 'd1': passenger: unknown participant 'P3'"),
    (_mut_duplicate_run, r"duplicate run: participant 'P1' is driver in condition 'mild' run 2"),
    (_mut_no_drives, r"participant 'P9'.*has no drives"),
    (_mut_bad_quat, r"expected a unit quaternion .* found norm 1\.41"),
    (_mut_euler_no_sequence, r"euler_deg needs an explicit sequence"),
    (_mut_euler_repeated_axis, r"invalid Euler rotation: Expected consecutive axes to be different, got xxy"),
    (_mut_unknown_key, r"unknown key 'mountng' \(did you mean 'mounting'\?\)"),
    (_mut_wrong_kind, r"sensor 'ic3' is a 'head_orientation', expected a 'vehicle_imu' sensor"),
    (_mut_vehicle_clock, r"vehicle IMU's clock is the reference timeline"),
    (_mut_same_people, r"driver and passenger are the same participant 'P1'"),
    (_mut_window_run, r"run 7 is not among this drive's runs \[1, 2\]"),
    (_mut_passenger_stream_no_passenger, r"passenger stream is given but the drive has no 'passenger'"),
    (_mut_bad_clock, r"key 'method': expected one of .* found 'xcor' \(did you mean 'xcorr'\?\)"),
    (_mut_duplicate_sensor, r"duplicate sensor id 'veh'"),
    (_mut_runs_type, r"key 'runs': expected a non-empty list of integers"),
]


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    CASES,
    ids=[
        "missing-file",
        "unknown-sensor",
        "unknown-participant",
        "duplicate-run",
        "participant-without-drives",
        "non-unit-quaternion",
        "euler-without-sequence",
        "euler-axis-twice-in-a-row",
        "unknown-key-hint",
        "sensor-of-wrong-kind",
        "vehicle-clock-not-shared",
        "driver-is-passenger",
        "window-for-unknown-run",
        "passenger-stream-without-passenger",
        "clock-method-typo",
        "duplicate-sensor-id",
        "runs-not-integers",
    ],
)
def test_bad_manifest_names_the_problem(tmp_path: Path, mutate: Any, pattern: str) -> None:
    data = _minimal()
    mutate(data)
    path = _write(tmp_path, data)
    if mutate is _mut_missing_file:
        (tmp_path / "nope" / "missing.txt").unlink()
    with pytest.raises(ManifestError) as info:
        load_session(path)
    assert any(re.search(pattern, p) for p in info.value.problems), info.value.problems
    assert str(path) in str(info.value)


def test_every_problem_is_listed_at_once(tmp_path: Path) -> None:
    data = _minimal()
    for mutate in (_mut_unknown_sensor, _mut_bad_quat, _mut_unknown_key, _mut_no_drives, _mut_duplicate_run):
        mutate(data)
    data["drives"][0]["vehicle_imu"]["file"] = "gone.txt"
    _touch_files(data, tmp_path)
    (tmp_path / "gone.txt").unlink()
    (tmp_path / "session.toml").write_text(_to_toml(data))
    with pytest.raises(ManifestError) as info:
        load_session(tmp_path / "session.toml")
    probs = info.value.problems
    for pattern in (
        r"unknown sensor 'ic4'",
        r"unit quaternion",
        r"unknown key 'mountng'",
        r"'P9'.*has no drives",
        r"duplicate run",
        r"file not found: 'gone\.txt'",
    ):
        assert any(re.search(pattern, p) for p in probs), (pattern, probs)
    assert f"({len(probs)} problems)" in str(info.value)


def test_check_files_false_skips_only_file_checks() -> None:
    s = parse_manifest(_minimal(), "/nonexistent-root", check_files=False)
    assert s.drives["d1"].vehicle_imu.path == Path("/nonexistent-root/v.txt").resolve()
    assert np.allclose(s.sensors["veh"].mounting.rotation().as_quat(), [0, 0, 0, 1])


def test_column_maps_are_paths_and_inputs(tmp_path: Path) -> None:
    data = _minimal()
    data["sensors"][1]["options"] = {"columns": "maps/ic3.toml"}
    path = _write(tmp_path, data)
    with pytest.raises(ManifestError, match=r"options: file not found: 'maps/ic3\.toml'") as info:
        load_session(path)
    # once per entry using the sensor (driver, passenger), not again by the column-map check
    assert len(info.value.problems) == 2, info.value.problems
    (tmp_path / "maps").mkdir()
    data["sensors"][1]["options"] = {"columns": "maps"}
    with pytest.raises(ManifestError, match=r"key 'columns': 'maps' is a folder") as info:
        load_session(_write(tmp_path, data))
    assert len(info.value.problems) == 2 and "None" not in str(info.value), info.value.problems
    data["sensors"][1]["options"] = {"columns": "maps/ic3.toml"}
    path = _write(tmp_path, data)
    (tmp_path / "maps" / "ic3.toml").write_text("[[stream]]\n")
    (tmp_path / "h1.txt.columns.toml").write_text("[[stream]]\n")
    s = load_session(path)
    assert s.drives["d1"].head_orientation["driver"].options["columns"] == str(
        (tmp_path / "maps/ic3.toml").resolve()
    )
    files = s.input_files()
    assert (tmp_path / "maps" / "ic3.toml").resolve() in files
    assert (tmp_path / "h1.txt.columns.toml").resolve() in files


@pytest.mark.parametrize("brackets", ["[]", "{}"])
def test_a_manifest_nested_100000_levels_deep_is_a_clear_error(tmp_path: Path, brackets: str) -> None:
    """tomllib recurses per level: 100 000 nested arrays (or inline tables) were a RecursionError."""
    n = 100_000
    body = (
        "x = " + brackets[0] * n + brackets[1] * n
        if brackets == "[]"
        else "x = " + "{a = " * n + "1" + "}" * n
    )
    (tmp_path / "session.toml").write_text(body + "\n", encoding="utf-8")
    with pytest.raises(
        ManifestError,
        match=r"session\.toml: session manifest is not valid TOML.*nested about \d+ levels deep",
    ):
        load_session(tmp_path)


def test_a_column_map_nested_too_deep_is_a_clear_error(tmp_path: Path) -> None:
    import msdata
    from msdata.errors import ParameterError

    csv = tmp_path / "log.csv"
    csv.write_text("t,ax\n0,1\n", encoding="utf-8")
    (tmp_path / "map.toml").write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n", encoding="utf-8")
    with pytest.raises(
        ParameterError, match=r"map\.toml: invalid TOML in the column map.*nested about 50000 levels"
    ):
        msdata.load(csv, format="columns", columns=str(tmp_path / "map.toml"))


def test_a_relative_path_climbing_out_of_the_session_folder_is_refused(tmp_path: Path) -> None:
    """``../../../../etc/passwd`` in a manifest was read (and its first line quoted in findings.csv);
    it is refused unless ``[session] recordings`` declares the folder; absolute paths stay allowed."""
    from sessions import make_session

    root = make_session(tmp_path / "lab" / "s", ["P01-mild"])
    text = (root / "session.toml").read_text(encoding="utf-8")
    elsewhere = tmp_path / "lab" / "drive"
    elsewhere.mkdir()
    (root / "raw" / "P01-mild" / "ic3_driver.csv").rename(elsewhere / "ic3_driver.csv")
    climbing = text.replace('"raw/P01-mild/ic3_driver.csv"', '"../drive/ic3_driver.csv"')
    (root / "session.toml").write_text(climbing, encoding="utf-8")
    with pytest.raises(ManifestError) as err:
        load_session(root)
    assert err.value.problems == [
        "drive 'P01-mild', head_orientation.driver: key 'file': '../drive/ic3_driver.csv' climbs out of the "
        f"session folder (to {elsewhere / 'ic3_driver.csv'}): give an absolute path, or declare the folder "
        "the recordings live in with [session] recordings = '...'"
    ]
    declared = climbing.replace("[session]\n", '[session]\nrecordings = "../drive"\n', 1)
    (root / "session.toml").write_text(declared, encoding="utf-8")
    assert elsewhere / "ic3_driver.csv" in load_session(root).input_files()
    absolute = text.replace('"raw/P01-mild/ic3_driver.csv"', f'"{elsewhere / "ic3_driver.csv"}"')
    (root / "session.toml").write_text(absolute, encoding="utf-8")
    assert elsewhere / "ic3_driver.csv" in load_session(root).input_files()

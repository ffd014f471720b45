"""The EV mission's ``svm_insert`` checks its ``model`` file when the mission is loaded: a model
that loads but cannot work is a mission error at ``file:line:col`` naming the model's field,
exit code 2, before anything moves (crafted skops files, trusted types only, no pickle)."""

from __future__ import annotations

import copy
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio
from sklearn.linear_model import LogisticRegression

from executive.cli.main import main
from perception.contact import load_contact_model

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "skills" / "data" / "contact_svm.skops"


def mission_with_model(folder: Path, model: str) -> tuple[Path, int, int]:
    """The EV mission copied into ``folder`` with ``model: MODEL`` in svm_insert's params;
    returns the file and the line and column of the model's value."""
    shutil.copytree(REPO / "missions" / "assets", folder / "assets")
    text = (REPO / "missions" / "ev_charging.yaml").read_text()
    anchor = "                target_depth_m: 0.0245\n"
    assert text.count(anchor) == 1 and "svm_insert" in text.split(anchor)[0].splitlines()[-2]
    text = text.replace(anchor, f"                model: {model}\n" + anchor)
    path = folder / "mission.yaml"
    path.write_text(text)
    line = text.split(f"model: {model}")[0].count("\n") + 1
    return path, line, len("                model: ") + 1


def crafted(folder: Path, name: str, change) -> str:
    model = copy.deepcopy(load_contact_model(SHIPPED))
    change(model)
    sio.dump(model, folder / name)
    return name


@pytest.mark.parametrize(("change", "field"), [
    (lambda m: m.normalizers_.__setitem__(0, 0.0), r"field 'normalizers_\[0\]': max\|Fx\| must be a finite number"),
    (lambda m: setattr(m, "svc_", LogisticRegression().fit(np.eye(2), [0, 1])),
     r"field 'svc_': expected a fitted sklearn\.svm\.SVC"),
    (lambda m: setattr(m.svc_, "support_vectors_", np.c_[m.svc_.support_vectors_, m.svc_.support_vectors_[:, 0]]),
     r"field 'svc_\.support_vectors_': expected shape \(\d+, 2\)"),
], ids=["zero normaliser", "wrong estimator", "wrong feature count"])
def test_a_bad_model_is_a_mission_load_error(tmp_path: Path, capsys: pytest.CaptureFixture[str], change,
                                             field: str) -> None:
    name = crafted(tmp_path, "bad.skops", change)
    path, line, column = mission_with_model(tmp_path, name)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:{line}:{column}: state 'insert/plug_in/push' (skill 'svm_insert'): params.model:" in err, err
    assert "Traceback" not in err
    assert re.search(r"bad\.skops: " + field, err), err


def test_a_good_model_validates(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    shutil.copy(SHIPPED, tmp_path / "good.skops")
    path, _, _ = mission_with_model(tmp_path, "good.skops")
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err

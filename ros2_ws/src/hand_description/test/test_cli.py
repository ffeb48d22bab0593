"""hand-description CLI: info table, generate, --help, error exit code 2."""

import subprocess
import sys

import yaml

from hand_description.cli import main
from hand_description.parameters import PRESET_DIR


def test_info_prints_table_and_mass(capsys):
    assert main(["info", "--preset", "pupin"]) == 0
    out = capsys.readouterr().out
    assert "total mass" in out and "23 joints" in out and "20 tendons" in out
    for name in ("thumb_abd", "wrist_pitch", "little_dip_tendon", "forearm_roll_servo"):
        assert name in out


def test_generate_to_folder(tmp_path, capsys):
    assert main(["generate", "--preset", "human22", "--out", str(tmp_path)]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"hand.xml", "scene.xml", "hand.urdf"}


def test_bad_file_exits_2_with_one_line(tmp_path, capsys):
    doc = yaml.safe_load((PRESET_DIR / "pupin.yaml").read_text())
    doc["reference_finger"]["distal"] = -0.01
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["info", "--preset", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "bad.yaml" in err and "reference_finger.distal" in err and "positive" in err


def test_python_m_help_explains_presets():
    out = subprocess.run([sys.executable, "-m", "hand_description", "--help"],
                         capture_output=True, text=True, check=True).stdout
    for preset in ("pupin", "dexterous17", "human22"):
        assert preset in out

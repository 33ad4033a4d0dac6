"""``detachwave report DIR`` checks DIR before it imports the plotting modules or creates anything."""
import json
import subprocess
import sys

PROBE = """
import json, sys
from detachwave.cli import main
rc = main(["report", sys.argv[1]])
print(json.dumps({"rc": rc, "matplotlib": "matplotlib" in sys.modules}))
"""


def _report(folder, cwd):
    out = subprocess.run([sys.executable, "-c", PROBE, str(folder)], cwd=cwd, capture_output=True, text=True,
                         timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_report_of_a_missing_folder(tmp_path):
    probe, err = _report("absent", tmp_path)
    assert probe == {"rc": 2, "matplotlib": False}
    assert "absent" in err and "does not exist" in err
    assert not (tmp_path / "absent").exists()


def test_report_of_a_folder_that_is_no_sweep(tmp_path):
    (tmp_path / "notes").mkdir()
    probe, err = _report("notes", tmp_path)
    assert probe == {"rc": 2, "matplotlib": False}
    assert "not a sweep folder" in err and "plan.csv" in err
    assert list((tmp_path / "notes").iterdir()) == []            # no report/ created

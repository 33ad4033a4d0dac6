"""The command line: exit codes and messages (user errors: code 2, one paragraph, no traceback)."""
from detachwave.cli import main


def test_config_show_prints_every_section(capsys):
    assert main(["config", "show"]) == 0
    out = capsys.readouterr().out
    for section in ("[geometry]", "[material]", "[contact]", "[loading]", "[solver]", "[output]"):
        assert section in out
    assert "Pa, Young's modulus" in out


def test_missing_config_file_is_exit_2(capsys, tmp_path):
    assert main(["run", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "Traceback" not in err


def test_unknown_override_key_is_exit_2(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[material]\nyoungs_modulus = 1e6\n")
    assert main(["run", str(cfg), "-o", str(tmp_path / "o"), "--set", "loading.speed=3"]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'speed' in section [loading]" in err


def test_invalid_value_names_the_key(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[material]\npoisson_ratio = 0.5\n")
    assert main(["run", str(cfg), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "material.poisson_ratio" in err


def test_verify_passes(capsys):
    assert main(["verify"]) == 0
    assert "FAILED" not in capsys.readouterr().out


def test_exit_code_of_a_command_reaches_the_shell(monkeypatch):
    """typer.Exit(n) inside a command must come out of main() as n (e.g. 3: the run went unstable)."""
    import detachwave.verification as ver
    monkeypatch.setattr(ver, "CHECKS", (lambda: ("always fails", 1.0, 2.0, 1e-3),))
    assert main(["verify"]) == 1


def test_bench_json_has_the_documented_keys(capsys):
    import json
    assert main(["bench", "--sizes", "400", "--steps", "5", "--threads", "1", "--repeats", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 1 and set(rows[0]) == {"elements", "steps", "threads", "wall_s", "element_cycles_per_s"}
    r = rows[0]
    assert r["steps"] == 5 and r["threads"] == 1
    assert abs(r["element_cycles_per_s"] - r["elements"] * r["steps"] / r["wall_s"]) < 1e-6 * r["element_cycles_per_s"]

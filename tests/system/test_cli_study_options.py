"""--jobs, --scheduler and --cache of every study verb (cli/study_options.py): refused before any work."""

import pytest

from retrofit_control.cli import main

VERBS = {
    "reproduce": ["reproduce", "--quick"],
    "topologies": ["topologies", "--quick"],
    "operators": ["operators", "--quick"],
    "grid study": ["grid", "study", "ieee68", "--quick"],
    "grid events": ["grid", "events", "ieee68"],
}


@pytest.fixture
def no_work(monkeypatch):
    """Every study function raises if it is called: a refusal must come before any work."""
    import retrofit_control.workflows.parallel as parallel

    def boom(*args, **kwargs):
        raise AssertionError("the study started")

    monkeypatch.setattr(parallel.StudyRunner, "map", boom)


@pytest.mark.parametrize("verb", sorted(VERBS))
def test_cache_inside_out_is_refused_before_any_work(verb, tmp_path, capsys, no_work):
    out = tmp_path / "out"
    code = main([*VERBS[verb], "--out", str(out), "--cache", str(out / "cache")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "--cache" in err and "inside the output" in err
    assert not out.exists()


@pytest.mark.parametrize("verb", ["reproduce", "grid study"])
def test_a_folder_that_is_not_a_cache_and_a_bad_scheduler_are_refused(verb, tmp_path, capsys, no_work):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    assert main([*VERBS[verb], "--out", str(tmp_path / "out"), "--cache", str(mine)]) == 2
    assert "not a task cache" in capsys.readouterr().err
    assert main([*VERBS[verb], "--out", str(tmp_path / "out"), "--scheduler", "tcp://host"]) == 2
    assert "protocol://host:port" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text() == "x"


def test_check_refuses_a_cache_that_holds_its_case(tmp_path, capsys, no_work):
    case = tmp_path / "case.toml"
    case.write_text("")
    code = main(["check", str(case), "--controller", str(tmp_path / "K.npz"), "--cache", str(tmp_path)])
    assert code == 2
    assert "--cache" in capsys.readouterr().err

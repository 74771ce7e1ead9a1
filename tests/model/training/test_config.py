from pathlib import Path

import pytest

from model.training.config import ConfigError, check_config, load_config
from tests.model.training.test_train import TINY

REPO = Path(__file__).resolve().parents[3]
TRAINING_CONFIGS = [p for p in sorted((REPO / "configs").glob("*.toml")) if p.name not in ("base.toml", "report_benchmark.toml")]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "run.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("path", TRAINING_CONFIGS, ids=lambda p: p.stem)
def test_every_committed_training_config_passes(path, monkeypatch):
    monkeypatch.chdir(REPO)  # init_from paths are relative to the repository root
    config = load_config(path.relative_to(REPO))
    assert config["config_file"] == str(path.relative_to(REPO))


def test_a_good_config_loads(tmp_path):
    assert load_config(write(tmp_path, TINY))["name"] == "tiny"


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (("jitter = 0.01", "jitter = [0.01, 0.0]"), "augmentation.jitter = [0.01, 0.0] must be"),
        (("jitter = 0.01", "jiter = 0.01"), "augmentation.jiter is not a setting"),
        (("jitter = 0.01", "jitter = 0.01\nframe_flip = 1.5"), "augmentation.frame_flip = 1.5 must be a probability in [0, 1]"),
        (('rotation = "so3"', 'rotation = "z"'), "augmentation.rotation = 'z' must be one of ['up', 'so3']"),
        (('neighbourhood = "mesh"', 'neighbourhood = "ball"'), "neighbourhood = 'ball' must be one of ['knn', 'mesh']"),
        (('neighbourhood = "mesh"', 'neighbourhood = "mesh"\ngraph = "ball"'), "graph = 'ball' must be one of ['delaunay', 'tangent']"),
        (('optimizer = "adam"', 'optimizer = "sgd"'), "optimizer = 'sgd' must be one of ['adam']"),
        (("min_lr = 0.0001", "min_lr = 0.01"), "min_lr = 0.01 must not exceed lr = 0.001"),
        (("batch = 4", "batch = 0"), "phases[0].batch = 0 must be a whole number >= 1"),
        (("k = 20", 'k = 20\ninit_from = "nowhere/missing.pt"'), "init_from = 'nowhere/missing.pt' must be the path of a checkpoint"),
        (("jitter = 0.01", "jitter = 0.01\n[class_repeat]\nteapot = 2"), "class_repeat = {'teapot': 2} must be a table"),
        (("seed = 0\n", ""), "seed is missing"),
    ],
)
def test_a_mistake_is_refused_at_load_naming_the_file_and_field(tmp_path, edit, expected):
    old, new = edit
    assert old in TINY
    path = write(tmp_path, TINY.replace(old, new, 1))
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(path) in str(error.value)
    assert expected in str(error.value)


def test_every_problem_is_listed_at_once():
    with pytest.raises(ConfigError) as error:
        check_config({"name": "x", "k": 0, "phases": [], "augmentation": {"shift": -1}})
    message = str(error.value)
    for part in ("seed is missing", "k = 0 must be", "phases is empty", "augmentation.shift = -1 must be"):
        assert part in message


def test_a_file_that_is_not_toml_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "name = \n"))


def test_a_config_states_only_what_differs_from_its_base(tmp_path):
    (tmp_path / "base.toml").write_text(TINY)
    child = tmp_path / "child.toml"
    child.write_text('extends = "base.toml"\nname = "child"\nlr = 0.0005\n[augmentation]\njitter = 0.0\n')
    config = load_config(child)
    base = load_config(tmp_path / "base.toml")
    assert config["name"] == "child" and config["lr"] == 0.0005
    assert config["augmentation"]["jitter"] == 0.0  # tables merge key by key...
    assert config["augmentation"]["rotation"] == base["augmentation"]["rotation"]  # ...keeping the base's other keys
    assert config["phases"] == base["phases"]
    loop = tmp_path / "loop.toml"
    loop.write_text('extends = "loop.toml"\nname = "loop"\n')
    with pytest.raises(ConfigError, match="extends itself"):
        load_config(loop)

"""The ROS 2 nodes' parameters without ROS 2: the shipped params YAMLs name exactly the
declared parameters with their defaults, and the gmapping / nav2_amcl names map onto configs
that egm accepts (a wrong field name would be rejected by the config overlay)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from egm_py import Slam
from egm_py.cli_ros2 import split_ros_args
from egm_py.ros2 import config

PARAMS = Path(config.__file__).resolve().parent / "params"
FILES = {
    "slam.yaml": ("slam_gmapping", config.SLAM),
    "localize.yaml": ("amcl", config.AMCL),
    "fuse.yaml": ("egm_fuse", config.FUSE),
    "sim.yaml": ("egm_sim", config.SIM),
}
EXAMPLES = {"laser_inputs", "cloud_inputs"}  # the fuse YAML shows example topics


@pytest.mark.parametrize("name", sorted(FILES))
def test_params_yaml_names_every_parameter_with_its_default(name):
    node, declared = FILES[name]
    doc = yaml.safe_load((PARAMS / name).read_text())
    got = dict(doc[node]["ros__parameters"])
    got.pop("use_sim_time", None)
    assert set(got) == set(declared), set(got) ^ set(declared)
    for k, v in got.items():
        if k in EXAMPLES:
            continue
        assert v == pytest.approx(declared[k]) if isinstance(v, float) else v == declared[k], k


def test_gmapping_parameters_configure_the_filter():
    over = config.slam_overlay({"particles": 7, "delta": 0.1, "maxUrange": 12.5, "srt": 0.3})
    cfg = Slam("egm", over).config()
    assert cfg["particles"] == 7 and cfg["resolution"] == 0.1 and cfg["usable_range"] == 12.5
    assert cfg["motion"]["str"] == 0.3  # gmapping's srt is applied as egm's str
    assert Slam("egm", config.slam_overlay({"clear_from": 1.3})).config()["clear_from"] == 1.3
    with pytest.raises(ValueError, match="clear_from"):
        Slam("egm", config.slam_overlay({"clear_from": -1.0}))
    # gmapping's defaults are egm's, but for maxUrange (80 m vs egm's 30 m)
    same = Slam("egm", config.slam_overlay({"maxUrange": 30.0})).config()
    assert same == Slam("egm").config()
    assert cfg["resampling"]["policy"] == {"kind": "ess", "threshold": 0.5}
    assert cfg["matcher"]["score"]["likelihood_sigma"] == 0.075
    # gm keeps its every-update resampling: resampleThreshold does not apply
    gm = Slam("gm", config.slam_overlay({}, "always")).config()
    assert gm["resampling"]["policy"] == {"kind": "always"}


def test_nav2_amcl_parameters_configure_amcl():
    from egm_py.nav import Amcl

    over = config.amcl_overlay({"min_particles": 50, "max_particles": 300, "alpha3": 0.4})
    grid = np.zeros((20, 20), dtype=np.float32)
    grid[0, :] = 1.0
    cfg = Amcl(grid, 0.1, (0.0, 0.0, 0.0), over).config()
    assert cfg["min_particles"] == 50 and cfg["max_particles"] == 300
    assert cfg["odom_alpha3"] == 0.4 and cfg["laser_max_beams"] == 60
    with pytest.raises(ValueError, match="likelihood_field"):
        config.amcl_overlay({"laser_model_type": "beam"})


def test_ros_args_are_split_from_own_options():
    assert split_ros_args(["bag", "--rate", "2", "--ros-args", "-p", "a:=1"]) == (
        ["bag", "--rate", "2"],
        ["--ros-args", "-p", "a:=1"],
    )
    assert split_ros_args([]) == ([], [])

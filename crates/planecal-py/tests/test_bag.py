"""planecal.read_bag on the bags of tests/data/rosbag (written by the Python mcap and rosbags
packages): the data set equals the extracted touch log's, the report lists every event."""
from pathlib import Path

import pytest

import planecal as pc

DATA = Path(__file__).resolve().parents[3] / "tests" / "data"
PLANES = DATA / "cli" / "planes.toml"


def test_read_bag_gives_the_touches_and_the_report():
    model = pc.Model.scara_rrp()
    data, report = pc.read_bag(model, PLANES, DATA / "rosbag" / "string_zstd.mcap", touch="topic:/planecal/touch")
    assert report["events"] == 7
    assert len(report["touches"]) == 6 and len(report["refused"]) == 1
    assert "moving" in report["refused"][0]["reason"]
    assert data.n_touches == 6
    assert all(t["method"] == "settled" for t in report["touches"])


def test_read_bag_errors_name_file_and_topic():
    model = pc.Model.scara_rrp()
    with pytest.raises(pc.InputError) as e:
        pc.read_bag(model, PLANES, DATA / "rosbag" / "bad_backwards.mcap", touch="topic:/planecal/touch")
    assert "backwards" in str(e.value) and "/joint_states" in str(e.value)
    with pytest.raises(pc.DataError):
        pc.read_bag(model, PLANES, DATA / "rosbag" / "string_zstd.mcap", touch="bus:/x")

"""Lane-id mapping (paper from the left, SUMO from the right) and the committed network."""

from __future__ import annotations

from pathlib import Path

import pytest

from spap.network import NET_FILE, diverge_position_m, road_length_m
from spap.network.build import build, strip_header
from spap.scenario.lanes import RAMP_LANE, paper_lane, sumo_lane_index


@pytest.mark.parametrize("paper, sumo", [(0, 2), (1, 1), (2, 0)])
def test_highway_lanes_map_both_ways(paper: int, sumo: int) -> None:
    assert sumo_lane_index(paper) == sumo
    assert paper_lane("approach", sumo) == paper
    assert paper_lane("main", sumo) == paper


def test_ramp_edge_is_paper_lane_3() -> None:
    assert paper_lane("ramp", 0) == RAMP_LANE == 3


@pytest.mark.parametrize("bad", [-1, 3, 4])
def test_non_highway_lanes_are_rejected(bad: int) -> None:
    with pytest.raises(ValueError):
        sumo_lane_index(bad)
    with pytest.raises(ValueError):
        paper_lane("approach", bad)


def test_build_script_reproduces_committed_network(tmp_path: Path) -> None:
    rebuilt = tmp_path / "highway.net.xml"
    build(rebuilt)
    assert strip_header(rebuilt.read_text()) == strip_header(NET_FILE.read_text())


def test_network_geometry() -> None:
    assert diverge_position_m() == pytest.approx(350.0)
    assert road_length_m() == pytest.approx(1350.0)

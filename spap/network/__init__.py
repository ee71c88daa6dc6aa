"""The highway network: plain XML sources, the generated .net.xml and its geometry."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

NETWORK_DIR = Path(__file__).resolve().parent
NET_FILE = NETWORK_DIR / "highway.net.xml"
SOURCES = {
    "node-files": NETWORK_DIR / "highway.nod.xml",
    "edge-files": NETWORK_DIR / "highway.edg.xml",
    "connection-files": NETWORK_DIR / "highway.con.xml",
}
NETCONVERT_OPTIONS = ["--no-internal-links", "true", "--no-turnarounds", "true"]
ROUTE_EDGES = {1: ("approach", "main"), 2: ("approach", "main"), 3: ("approach", "ramp")}


def _lane_length_m(edge: ET.Element) -> float:
    """[m] the length of an edge's (first) lane."""
    lane = edge.find("lane")
    if lane is None or lane.get("length") is None:
        raise RuntimeError(f"{NET_FILE}: edge {edge.get('id')!r} has no lane with a length")
    return float(lane.get("length", "nan"))


@lru_cache(maxsize=1)
def diverge_position_m() -> float:
    """[m] road position where the off-ramp leaves the rightmost lane (end of edge 'approach')."""
    root = ET.parse(NET_FILE).getroot()
    for edge in root.iter("edge"):
        if edge.get("id") == "approach":
            return _lane_length_m(edge)
    raise RuntimeError(f"{NET_FILE} has no edge 'approach'")


@lru_cache(maxsize=1)
def road_length_m() -> float:
    """[m] length of the straight route approach + main."""
    root = ET.parse(NET_FILE).getroot()
    lengths = {
        e.get("id"): _lane_length_m(e) for e in root.iter("edge") if e.get("function") != "internal"
    }
    return lengths["approach"] + lengths["main"]

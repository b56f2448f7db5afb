"""Scene data: validation of nodes and paths, world vertices, bounds."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.viewer.scene import CameraView, LineNode, MeshNode, PointsNode, Scene

TRI = (np.eye(3), np.array([[0, 1, 2]]))
CAM = CameraView([3.0, 0.0, 1.0], [0.0, 0.0, 1.0])


def test_world_vertices_apply_the_transform() -> None:
    T = np.eye(4)
    T[:3, :3] = [[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]]  # similarity: rotate and scale 2
    T[:3, 3] = [1.0, 2.0, 3.0]
    node = MeshNode("a/b", *TRI, T)
    np.testing.assert_allclose(node.world_vertices(), [[1.0, 4.0, 3.0], [-1.0, 2.0, 3.0], [1.0, 2.0, 5.0]])
    assert not node.vertices.flags.writeable


def test_segments_of_strips_and_pairs() -> None:
    pts = np.arange(12.0).reshape(4, 3)
    assert LineNode("s", pts).segments().shape == (3, 2, 3)
    assert LineNode("p", pts, strip=False).segments().shape == (2, 2, 3)


@pytest.mark.parametrize(
    "make",
    [
        lambda: MeshNode("m", np.eye(3), [[0, 1, 3]], np.eye(4)),  # face index out of range
        lambda: MeshNode("m", np.eye(3), [[0, 1, 2]], np.eye(3)),  # transform not 4x4
        lambda: MeshNode("m", [[0, 0, np.nan]] * 3, [[0, 1, 2]], np.eye(4)),  # non-finite vertex
        lambda: LineNode("l", [[0, 0, 0]]),  # one point
        lambda: LineNode("l", np.zeros((3, 3)), strip=False),  # odd number of segment ends
        lambda: PointsNode("p", np.zeros((2, 2))),  # not 3D
        lambda: PointsNode("p", np.zeros((2, 3)), rgb=(1.5, 0, 0)),  # colour out of range
        lambda: CameraView([1, 1, 1], [1, 1, 1]),  # eye on target
    ],
)
def test_bad_nodes_are_refused(make) -> None:
    with pytest.raises(InvalidInput):
        make()


@pytest.mark.parametrize("paths", [["a", "a"], ["/a"], ["a/"], ["a//b"], [""]])
def test_bad_paths_are_refused(paths) -> None:
    with pytest.raises(InvalidInput):
        Scene(tuple(PointsNode(p, np.zeros((1, 3))) for p in paths), CAM)


def test_lookup_and_bounds() -> None:
    scene = Scene((PointsNode("x/p", [[0, 0, 0], [1, 2, 3]]), LineNode("y/l", [[-1, 0, 0], [0, 0, 5]])), CAM)
    assert scene.node("x/p").path == "x/p" and [n.path for n in scene.under("x")] == ["x/p"]
    with pytest.raises(KeyError):
        scene.node("z")
    np.testing.assert_allclose(scene.bounds(), [[-1, 0, 0], [1, 2, 5]])

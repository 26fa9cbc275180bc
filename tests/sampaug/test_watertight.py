import numpy as np
import pytest
import trimesh

from sampaug.watertight import ChairRejected, make_watertight


def _box(offset=(0.0, 0.0, 0.0)):
    return trimesh.creation.box((0.4, 0.4, 0.4)).apply_translation(offset)


def test_closed_mesh_is_kept():
    mesh = make_watertight(_box(), "box.obj")
    assert mesh.metadata["watertight_repair"] == "none"
    assert mesh.volume == pytest.approx(0.064)


def test_hole_is_filled():
    box = _box()
    holed = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)
    assert not holed.is_watertight
    mesh = make_watertight(holed, "holed.obj")
    assert mesh.is_watertight and mesh.metadata["watertight_repair"] == "fill_holes"
    assert mesh.volume == pytest.approx(0.064)


def test_overlapping_shells_are_united():
    # Two closed, overlapping shells: "watertight" edge-wise but with a wrong inside/outside
    # parity in the overlap; the union fixes it.
    soup = trimesh.util.concatenate([_box(), _box((0.2, 0.0, 0.0))])
    mesh = make_watertight(soup, "soup.obj")
    assert mesh.metadata["watertight_repair"] == "component_union"
    assert mesh.volume == pytest.approx(0.4 * 0.4 * 0.6)


def test_non_manifold_mesh_falls_back_to_voxels():
    box = _box()
    # A fin glued to one edge makes that edge non-manifold (three faces), which hole filling and
    # the shell union cannot fix.
    fin_vertex = len(box.vertices)
    edge = box.edges_unique[0]
    fin = trimesh.Trimesh(np.vstack([box.vertices, [[0.0, 0.5, 0.5]]]),
                          np.vstack([box.faces, [[edge[0], edge[1], fin_vertex]]]), process=False)
    mesh = make_watertight(fin, "fin.obj")
    assert mesh.is_watertight
    assert mesh.metadata["watertight_repair"] == "voxel_remesh"
    assert mesh.volume == pytest.approx(0.064, rel=0.15)


@pytest.mark.parametrize(
    "mesh, reason",
    [
        (trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int)), "no faces"),
        (trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False), "degenerate"),
        (trimesh.Trimesh([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False), "non-finite"),
    ],
)
def test_unusable_meshes_are_rejected_naming_the_file(mesh, reason):
    with pytest.raises(ChairRejected, match=reason) as error:
        make_watertight(mesh, "/data/future/abc/raw_model.obj")
    assert "/data/future/abc/raw_model.obj" in str(error.value)
    assert reason in error.value.reason

import pytest

from loco3dfront.meshes import MeshLibrary, MeshLoadError, load_obj


@pytest.mark.parametrize(
    "text,reason",
    [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n", "face index out of range"),
        ("v 0 0 zz\nv 1 0 0\nf 1 2 3\n", "does not parse"),
        ("hello\n", "no triangle faces"),
    ],
)
def test_bad_obj_names_file_and_reason(tmp_path, text, reason):
    path = tmp_path / "raw_model.obj"
    path.write_text(text)
    with pytest.raises(MeshLoadError) as error:
        load_obj(path)
    assert str(path) in str(error.value) and reason in str(error.value)


def test_missing_file(tmp_path):
    with pytest.raises(MeshLoadError, match="file not found"):
        load_obj(tmp_path / "nope.obj")


def test_library_loads_once_per_jid(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "raw_model.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    library = MeshLibrary(tmp_path)
    first = library.model("a")
    assert library.model("a") is first and library.loads == 1
    assert not library.has_model("b")

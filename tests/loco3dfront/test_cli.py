import json

import imageio.v3 as iio

from loco3dfront.cli import main
from tests.loco3dfront.fixtures.rooms import MINIMAL_DIR


def test_rooms_then_show_room(tmp_path, capsys):
    assert main(["rooms", "--out", str(tmp_path / "d"), "--houses", "1", "--seed", "2", "--variants", "1"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["houses"] == 1 and summary["rooms"] >= 1
    house = next((tmp_path / "d" / "3D-FRONT").glob("*.json"))
    instance = json.loads(house.read_text())["scene"]["room"][0]["instanceid"]
    png = tmp_path / "room.png"
    assert main(["show-room", str(house), "--room", instance, "--out", str(png)]) == 0
    assert iio.imread(png).ndim == 3


def test_show_room_reports_skips_and_errors(tmp_path, capsys):
    house = MINIMAL_DIR / "3D-FRONT" / "minimal_house.json"
    assert main(["show-room", str(house), "--room", "LivingRoom-7", "--out", str(tmp_path / "a.png"), "--mirrored"]) == 0
    assert json.loads(capsys.readouterr().out)["skips"]["missing_model"] == 1
    assert main(["show-room", str(house), "--room", "Library-9", "--out", str(tmp_path / "b.png")]) == 2
    assert "jid-broken" in capsys.readouterr().err
    assert main(["show-room", str(house), "--room", "Nope-1", "--out", str(tmp_path / "c.png")]) == 2

"""The studio's guard and its checks of what comes in, over real HTTP to a running server."""

from __future__ import annotations

import http.client
import json
from pathlib import Path

import pytest

from stillwave.errors import InputError
from stillwave.studio.workspace import new_scene_name, scene_dir, scene_file


def request(server, method: str, path: str, *, body: bytes | None = None, headers: dict | None = None,
            token: bool = True) -> tuple[int, str]:
    c = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    h = {"Host": f"127.0.0.1:{server.port}", **(headers or {})}
    if token:
        path += ("&" if "?" in path else "?") + f"token={server.token}"
    c.request(method, path, body=body, headers=h)
    r = c.getresponse()
    out = r.status, r.read().decode("utf-8", "replace")
    c.close()
    return out


def test_it_listens_on_127_0_0_1_only(server):
    assert server.base.startswith("http://127.0.0.1:")


@pytest.mark.parametrize("path", ["/", "/api/info", "/api/scenes", "/static/app.js", "/api/scenes/x/events"])
def test_a_request_without_the_token_is_refused(server, path):
    status, text = request(server, "GET", path, token=False)
    assert status == 403 and "token" in text
    status, _ = request(server, "GET", path + "?token=" + "x" * len(server.token), token=False)
    assert status == 403


def test_the_token_opens_the_page(server):
    status, text = request(server, "GET", "/")
    assert status == 200 and "stillwave studio" in text and server.token in text


def test_a_foreign_host_header_is_refused(server):  # DNS rebinding: evil.example resolving to 127.0.0.1
    status, text = request(server, "GET", "/api/info", headers={"Host": f"evil.example:{server.port}"})
    assert status == 421 and "Host" in text


def test_a_request_from_another_origin_is_refused(server):  # CSRF from a web page with a stolen token
    status, _ = request(server, "POST", "/api/upload?filename=a.jpg", body=b"x",
                        headers={"Origin": "http://evil.example"})
    assert status == 403


def test_an_oversized_upload_is_refused(server):
    status, text = request(server, "POST", "/api/upload?filename=big.jpg", body=b"\xff" * 600_000)
    assert status == 413 and "0.5 MB" in json.loads(text)["error"]


def test_a_corrupt_photo_is_refused_with_the_loaders_message(server):
    status, text = request(server, "POST", "/api/upload?filename=broken.jpg", body=b"\xff\xd8\xff\xe0 not really a jpeg")
    err = json.loads(text)["error"]
    assert status == 400 and "broken.jpg" in err and "upload" not in err
    assert not any(p.name.startswith("broken") for p in server.workspace.iterdir())


@pytest.mark.parametrize("path", ["/api/scenes/..%2F..%2Fetc/file/passwd", "/api/scenes/../file/scene.json",
                                  "/api/scenes/.hidden", "/api/scenes/x/file/..%2Fscene.json",
                                  "/api/scenes/x/file/%2Fetc%2Fpasswd"])
def test_path_traversal_is_refused(server, path):
    status, _ = request(server, "GET", path)
    assert status in (400, 404)


def test_names_are_checked(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "scene.json").write_text("{}")
    for bad in ("..", "../a", "a/../a", ".a", "/etc", "a/b", "", " a"):
        with pytest.raises(InputError):
            scene_dir(tmp_path, bad)
    (tmp_path / "link").symlink_to(tmp_path.parent)
    with pytest.raises(InputError):
        scene_dir(tmp_path, "link")
    assert scene_dir(tmp_path, "a") == (tmp_path / "a").resolve()
    with pytest.raises(InputError):
        scene_file(tmp_path, "a", "../../etc/passwd")
    assert new_scene_name(tmp_path, "../../a.jpg") == "a-2"
    assert new_scene_name(tmp_path, "C:\\x\\..\\My lake!.JPG") == "My-lake"
    assert new_scene_name(tmp_path, "....jpg") == "photo"


def test_localhost_is_our_host_too(server):
    status, _ = request(server, "GET", "/api/info", headers={"Host": f"localhost:{server.port}"})
    assert status == 200
    status, _ = request(server, "GET", "/api/info", headers={"Host": f"127.0.0.1:{server.port + 1}"})
    assert status == 421


def test_the_command_line_target(tmp_path):
    from stillwave.animation import example_photo
    from stillwave.studio.server import _resolve_target
    from stillwave.studio.settings import StudioSettings

    ws = tmp_path / "ws"
    ws.mkdir()
    photo = tmp_path / "My Lake.jpg"
    photo.write_bytes(example_photo().read_bytes())
    settings = StudioSettings(workspace=str(ws))
    assert _resolve_target(str(photo), settings) == (ws.resolve(), "My-Lake")
    assert _resolve_target(str(photo), settings) == (ws.resolve(), "My-Lake")  # the same scene again
    assert _resolve_target(str(ws / "My-Lake"), StudioSettings()) == (ws.resolve(), "My-Lake")
    with pytest.raises(InputError, match="not a folder directly inside"):
        _resolve_target(str(ws / "My-Lake"), StudioSettings(workspace=str(tmp_path)))
    with pytest.raises(InputError, match="not found"):
        _resolve_target(str(tmp_path / "nothing.jpg"), settings)

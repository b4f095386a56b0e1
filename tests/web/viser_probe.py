"""A headless viser client speaking the wire protocol, for scene tests without a browser.

It keeps what the server sent (scene nodes by name, GUI elements by uuid, notifications) and
sends what a browser would (the camera, GUI values, button presses, clicks, file uploads).
It relies on viser 1.1.1's private message classes and frame layout (viser is pinned):
``[u64 msgpack size][u64 compressed size][zstd(msgpack)][pad to 8][raw buffers, 8-aligned]``,
numpy arrays travelling as ``{"__binary_index": i, "dtype": ...}`` placeholders.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable
from typing import Any

import msgspec
import numpy as np
import viser
import zstandard
from viser import _messages as m
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

#: GUI elements that show something and take no input.
DISPLAY_ONLY = frozenset(
    {"GuiFolderMessage", "GuiMarkdownMessage", "GuiUplotMessage", "GuiHtmlMessage",
     "GuiProgressBarMessage", "GuiImageMessage", "GuiTabGroupMessage"}
)  # fmt: skip


def decode_frame(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame, numpy arrays restored (flat)."""
    size = int.from_bytes(raw[0:8], "little")
    packed = int.from_bytes(raw[8:16], "little")
    inner = msgspec.msgpack.decode(
        zstandard.ZstdDecompressor().decompress(raw[16 : 16 + packed], max_output_size=size)
    )
    buffers: list[bytes] = []
    offset = 16 + packed
    for length in inner.get("binaryBufferLengths", ()):
        offset += (8 - offset % 8) % 8
        buffers.append(raw[offset : offset + length])
        offset += length

    def restore(value: Any) -> Any:
        if isinstance(value, dict):
            if "__binary_index" in value and "dtype" in value:
                return np.frombuffer(buffers[value["__binary_index"]], dtype=value["dtype"])
            return {k: restore(v) for k, v in value.items()}
        if isinstance(value, list):
            return [restore(v) for v in value]
        return value

    return [restore(msg) for msg in inner["messages"]]


class ViserProbe:
    """One connected client; state is updated by a reader thread."""

    def __init__(self, url: str) -> None:
        self.ws: ClientConnection = connect(
            url, subprotocols=[Subprotocol(f"viser-v{viser.__version__}")], max_size=None
        )
        self.nodes: dict[str, dict[str, Any]] = {}
        self.gui: dict[str, dict[str, Any]] = {}
        self.notifications: list[dict[str, Any]] = []
        self.click_enabled = False
        self._cv = threading.Condition()
        self._closed = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.send(
            m.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0),
                position=(0.0, 0.0, 10.0),
                fov=1.0,
                near=0.01,
                far=100.0,
                image_height=600,
                image_width=800,
                look_at=(0.0, 0.0, 0.0),
                up_direction=(0.0, 0.0, 1.0),
            )
        )

    def close(self) -> None:
        self._closed = True
        self.ws.close()
        self._reader.join(5)

    # -- receiving ----------------------------------------------------------------------

    def _read(self) -> None:
        try:
            while not self._closed:
                raw = self.ws.recv()
                assert isinstance(raw, bytes)
                with self._cv:
                    for msg in decode_frame(raw):
                        self._apply(msg)
                    self._cv.notify_all()
        except Exception:
            with self._cv:
                self._closed = True
                self._cv.notify_all()

    def _apply(self, msg: dict[str, Any]) -> None:
        kind = msg.pop("type")
        if kind in ("NotificationShowMessage", "NotificationUpdateMessage"):
            self.notifications.append(msg["props"])
        elif kind == "ScenePointerEnableMessage":
            if msg.get("event_type") == "click":
                self.click_enabled = bool(msg.get("modifiers"))
        elif kind == "GuiUpdateMessage":
            self.gui.setdefault(msg["uuid"], {}).update(msg["updates"])
        elif kind == "GuiRemoveMessage":
            self._remove_gui(msg["uuid"])
        elif kind.startswith("Gui") and "props" in msg and "uuid" in msg:
            entry = {"type": kind, "container": msg.get("container_uuid"), **msg["props"]}
            if "value" in msg:
                entry["value"] = msg["value"]
            self.gui[msg["uuid"]] = entry
        elif kind == "SceneNodeUpdateMessage":
            self.nodes.setdefault(msg["name"], {}).update(msg["updates"])
        elif kind == "RemoveSceneNodeMessage":
            name = msg["name"]
            for key in [k for k in self.nodes if k == name or k.startswith(name + "/")]:
                del self.nodes[key]
        elif kind == "SetPositionMessage":
            self.nodes.setdefault(msg["name"], {})["position"] = tuple(msg["position"])
        elif kind == "SetOrientationMessage":
            self.nodes.setdefault(msg["name"], {})["wxyz"] = tuple(msg["wxyz"])
        elif kind == "SetSceneNodeVisibilityMessage":
            self.nodes.setdefault(msg["name"], {})["visible"] = msg["visible"]
        elif "name" in msg and "props" in msg:
            node = self.nodes.setdefault(msg["name"], {})
            node.update({"type": kind, **msg["props"]})

    def _remove_gui(self, key: str) -> None:
        """Forget a GUI element and everything inside it (a folder's children)."""
        self.gui.pop(key, None)
        for child in [k for k, e in self.gui.items() if e.get("container") == key]:
            self._remove_gui(child)

    def wait_for(self, what: Callable[[], Any], timeout_s: float = 20.0, why: str = "") -> Any:
        """Wait until ``what()`` is truthy (evaluated under the state lock); return it."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while True:
                value = what()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    raise AssertionError(f"timed out waiting for {why or what}")
                self._cv.wait(min(left, 0.2))

    # -- looking up ---------------------------------------------------------------------

    def find(self, label: str) -> str:
        """The uuid of the GUI element labelled ``label`` (waits for it)."""

        def lookup() -> str | None:
            for key, entry in self.gui.items():
                if entry.get("label") == label:
                    return key
            return None

        return str(self.wait_for(lookup, why=f"GUI element {label!r}"))

    def value(self, label: str) -> Any:
        with self._cv:
            return self.gui[self.find(label)].get("value")

    def labels(self, inputs_only: bool = False) -> set[str]:
        """The labels of the GUI elements shown now (only those one can change, if asked)."""
        with self._cv:
            return {
                str(e["label"])
                for e in self.gui.values()
                if "label" in e and not (inputs_only and e.get("type") in DISPLAY_ONLY)
            }

    def input_ids(self) -> set[str]:
        """The uuids of the GUI elements one can change (called under the state lock)."""
        return {k for k, e in self.gui.items() if e.get("type") not in DISPLAY_ONLY}

    def titles(self) -> list[str]:
        """The titles of the notifications received so far."""
        with self._cv:
            return [str(n.get("title")) for n in self.notifications]

    def wait_note(self, title: str, timeout_s: float = 20.0) -> dict[str, Any]:
        """Wait for a notification titled ``title``; return it."""
        return dict(
            self.wait_for(
                lambda: next((n for n in self.notifications if n.get("title") == title), None),
                timeout_s,
                why=f"a notification {title!r}",
            )
        )

    def node(self, name: str) -> dict[str, Any]:
        with self._cv:
            return dict(self.nodes.get(name, {}))

    # -- sending ------------------------------------------------------------------------

    def send(self, message: m.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def send_value(self, key: str, value: Any) -> None:
        """Send a value for the GUI element ``key`` (any uuid: also one this client was never
        shown, as a hostile client could)."""
        self.send(m.GuiUpdateMessage(key, {"value": value}))

    def set(self, label: str, value: Any) -> None:
        """Set an input's value as a user would (the server does not echo it back)."""
        key = self.find(label)
        with self._cv:
            self.gui[key]["value"] = value
        self.send(m.GuiUpdateMessage(key, {"value": value}))

    def press(self, label: str, option: str | None = None) -> None:
        """Press a button (or a button group's ``option``)."""
        self.send(m.GuiUpdateMessage(self.find(label), {"value": option or True}))

    def click_ground(self, x_m: float, y_m: float, wait: bool = True) -> None:
        """Click the ground at (x, y) with a ray straight down from 10 m (after the server
        asked for clicks, unless ``wait`` is False)."""
        if wait:
            self.wait_for(lambda: self.click_enabled, why="a click handler")
        self.send(
            m.ScenePointerMessage(
                event_type="click",
                ray_origin=(x_m, y_m, 10.0),
                ray_direction=(0.0, 0.0, -1.0),
                screen_pos=((0.5, 0.5),),
                modifier=None,
            )
        )

    def upload(self, label: str, filename: str, content: bytes) -> None:
        """Upload a file through an upload button."""
        self.upload_to(self.find(label), filename, content)

    def upload_to(self, button: str, filename: str, content: bytes) -> None:
        """Upload a file through the upload button ``button`` (any uuid)."""
        transfer = str(uuid.uuid4())
        self.send(m.FileTransferStartUpload(button, transfer, filename, "*/*", 1, len(content)))
        self.send(m.FileTransferPart(button, transfer, 0, content))

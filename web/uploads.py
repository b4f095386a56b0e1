"""File uploads through the scene, refused at their start when too large.

A browser's upload button first sends the file's name and declared size
(``FileTransferStartUpload``), then the file in parts of ``UPLOAD_PART_BYTES``
(``FileTransferPart``); viser buffers every part in memory and checks the total only when the
last has come. :func:`guard_uploads` puts a check in front of viser's own handlers on one
client's connection: a declared size over the console's limit, or more parts than that size
needs, is refused before a byte is buffered, with a notification naming the limit; a part that
would take the transfer past its declared size ends the transfer and drops what it had.

It reads viser 1.1.1's handlers on the client's GUI (``_handle_file_transfer_start``,
``_handle_file_transfer_part``, ``_current_file_upload_states``; viser is pinned exactly, and
the wire-level tests cover it).
"""

from __future__ import annotations

import math

import viser
from viser import _messages
from viser.infra import ClientId

#: The part size of viser 1.1.1's upload button (``client/src/components/UploadButton.tsx``:
#: ``chunkSize = 512 * 1024``).
UPLOAD_PART_BYTES = 512 * 1024


def _refuse(client: viser.ClientHandle, filename: str, why: str) -> None:
    client.add_notification(
        "Upload refused", f"{filename}: {why}", color="red", auto_close_seconds=10.0
    )


def too_large(size_bytes: int, max_bytes: int) -> str:
    """Why an upload of ``size_bytes`` is refused (the limit and how to raise it)."""
    return (
        f"the file has {size_bytes:,} bytes; the limit is {max_bytes:,} "
        "(CARGA_MAX_MAP_UPLOAD_BYTES): use a coarser map or raise the limit"
    )


def guard_uploads(client: viser.ClientHandle, max_bytes: int) -> None:
    """Refuse ``client``'s uploads of more than ``max_bytes`` at their start (see the module).

    Args:
        client: a connected client (its own connection carries its uploads).
        max_bytes: the largest file taken.
    """
    gui = client.gui
    interface = gui._websock_interface
    start, part = gui._handle_file_transfer_start, gui._handle_file_transfer_part
    states = gui._current_file_upload_states

    def on_start(client_id: ClientId, message: _messages.FileTransferStartUpload) -> None:
        size = message.size_bytes
        if size > max_bytes:
            _refuse(client, message.filename, too_large(size, max_bytes))
            return
        needed = math.ceil(size / UPLOAD_PART_BYTES)
        if size < 0 or not 0 <= message.part_count <= max(needed, 1):
            _refuse(client, message.filename, f"{message.part_count} parts for {size} bytes")
            return
        start(client_id, message)

    def on_part(client_id: ClientId, message: _messages.FileTransferPart) -> None:
        state = states.get(message.transfer_uuid)
        if state is not None and (
            state["transferred_bytes"] + len(message.content) > state["total_bytes"]
        ):
            states.pop(message.transfer_uuid, None)
            _refuse(client, state["filename"], "more bytes came than the file declared")
            return
        part(client_id, message)

    interface.unregister_handler(_messages.FileTransferStartUpload, start)
    interface.unregister_handler(_messages.FileTransferPart, part)
    interface.register_handler(_messages.FileTransferStartUpload, on_start)
    interface.register_handler(_messages.FileTransferPart, on_part)

"""``python -m dashboards.stream FILE URL``: send a recording into a running Rerun server.

The data goes to the server's gRPC proxy (``rerun+http://host:port/proxy``) under the file's
own application and recording ids, so that the viewer shows one recording, the file's; then
the stream disconnects and the process ends. ``dashboards.report.replay`` runs it beside an
empty ``rerun --serve-web`` (which idles at 0.0 cores that way; docs/recording.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

import rerun as rr
from rerun.chunk import RrdReader

__all__ = ["stream_file"]


def stream_file(file: Path, grpc_url: str) -> None:
    try:
        found = RrdReader(file).recordings()
    except Exception:  # a truncated or corrupt file: the viewer shows what it holds
        found = []
    app_id, recording_id = ((found[0].application_id, found[0].recording_id) if found
                            else ("teleop", None))
    stream = rr.RecordingStream(app_id, recording_id=recording_id)
    try:
        stream.connect_grpc(grpc_url)
        stream.log_file_from_path(file)
        stream.flush()
    finally:
        stream.disconnect()


if __name__ == "__main__":
    stream_file(Path(sys.argv[1]), sys.argv[2])

"""Which sinks a recorder writes to (rerun-free, so that every service can read the config)."""

from __future__ import annotations

from urllib.parse import quote

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["SinkConfig"]


class SinkConfig(BaseModel):
    """Sinks of one recorder (ports are TCP ports on ``bind``, loopback by default)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    spawn: bool = False
    web: bool = False
    rrd_path: str | None = None
    bind: str = "127.0.0.1"
    viewer_port: int = Field(9876, ge=1, le=65535)
    web_port: int = Field(9090, ge=1, le=65535)
    web_grpc_port: int = Field(9877, ge=1, le=65535)
    memory_limit: str = "25%"

    @property
    def web_url(self) -> str:
        """The page to open in a browser (the viewer connects to the gRPC proxy itself)."""
        return f"http://{self.bind}:{self.web_port}/?url={quote(self.web_grpc_url, safe='')}"

    @property
    def web_grpc_url(self) -> str:
        return f"rerun+http://{self.bind}:{self.web_grpc_port}/proxy"

    @property
    def any(self) -> bool:
        return self.spawn or self.web or self.rrd_path is not None

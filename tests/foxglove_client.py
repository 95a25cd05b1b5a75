"""A minimal Foxglove WebSocket protocol client for tests and benchmarks (``websockets``), parsing
the server's messages itself: JSON ``serverInfo`` / ``advertise`` / ``time``, binary
``messageData`` (opcode 1: u32 subscription id, u64 log time [ns], payload) and
``fetchAssetResponse`` (opcode 4: u32 request id, u8 status, u32 error length, error, data).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any

import websockets

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 1
FETCH_ASSET_RESPONSE = 4


@dataclass(frozen=True)
class MessageData:
    subscription_id: int
    log_time_ns: int
    payload: bytes


@dataclass
class FoxgloveClient:
    ws: Any
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    """Advertised channels by id."""
    messages: list[MessageData] = field(default_factory=list)
    assets: dict[int, tuple[int, str, bytes]] = field(default_factory=dict)
    """Request id → (status, error, data)."""
    _next_sub: int = 1

    @classmethod
    async def connect(cls, url: str) -> FoxgloveClient:
        ws = await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None, max_queue=4)  # type: ignore[arg-type]
        return cls(ws)

    def channel_by_topic(self, topic: str) -> dict[str, Any] | None:
        return next((c for c in self.channels.values() if c["topic"] == topic), None)

    def handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            message = json.loads(frame)
            if message["op"] == "serverInfo":
                self.server_info = message
            elif message["op"] == "advertise":
                for channel in message["channels"]:
                    self.channels[channel["id"]] = channel
            elif message["op"] == "unadvertise":
                for channel_id in message["channelIds"]:
                    self.channels.pop(channel_id, None)
            return
        opcode = frame[0]
        if opcode == MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            self.messages.append(MessageData(sub_id, log_time, bytes(frame[13:])))
        elif opcode == FETCH_ASSET_RESPONSE:
            request_id, status, error_len = struct.unpack_from("<IBI", frame, 1)
            error = bytes(frame[10 : 10 + error_len]).decode()
            self.assets[request_id] = (status, error, bytes(frame[10 + error_len :]))

    async def receive(self, timeout_s: float) -> bool:
        """Handle one frame; ``False`` if none came within ``timeout_s``."""
        import asyncio

        try:
            frame = await asyncio.wait_for(self.ws.recv(), timeout_s)
        except TimeoutError:
            return False
        self.handle(frame)
        return True

    async def subscribe(self, channel_id: int) -> int:
        sub_id = self._next_sub
        self._next_sub += 1
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel_id}]}))
        return sub_id

    async def fetch_asset(self, uri: str, request_id: int) -> None:
        await self.ws.send(json.dumps({"op": "fetchAsset", "uri": uri, "requestId": request_id}))

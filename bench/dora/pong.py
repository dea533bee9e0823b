"""dora-rs pong node: echoes every ping."""

from __future__ import annotations

from dora import Node


def main() -> None:
    node = Node()
    for event in node:
        if event["type"] == "INPUT" and event["id"] == "ping":
            node.send_output("pong", event["value"])
        elif event["type"] == "STOP":
            break


if __name__ == "__main__":
    main()

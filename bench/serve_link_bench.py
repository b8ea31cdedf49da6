#!/usr/bin/env python3
"""What the proxy adds over a rate-limited network link, cut-through against store-and-forward.

The deployment it models: the policy server and `gazeprompt serve` on one machine, the robot's
openpi client on another. Here the "robot" is a network namespace joined to this one by a veth
pair shaped with tc tbf (default 1 Gbit/s each way); the upstream is a minimal openpi-style
server (openpi-client's msgpack codec, `websockets`) answering a fixed action chunk; the client
sends observations with three 224x224x3 uint8 images. Round trips are timed directly to the
upstream and through the proxy (`--cue none`, default cut-through, then `--store-and-forward`),
interleaved in blocks of 20, all over the shaped link. Needs root (ip netns, tc). Prints one JSON
line per mode.

  sudo $VENV/bin/python bench/serve_link_bench.py --bin build/bin/gazeprompt [--rate 1gbit] [--requests 200]

($VENV: the Python environment scripts/setup.sh prints, with openpi-client and websockets.)
"""
import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time

import numpy as np

NS, HOST_IF, NS_IF = "gpbench", "gpbv0", "gpbv1"
HOST_IP, NS_IP = "10.78.0.1", "10.78.0.2"


def sh(*cmd, check=True):
    return subprocess.run(cmd, check=check, capture_output=True, text=True)


def link_up(rate):
    link_down()
    sh("ip", "netns", "add", NS)
    sh("ip", "link", "add", HOST_IF, "type", "veth", "peer", "name", NS_IF)
    sh("ip", "link", "set", NS_IF, "netns", NS)
    sh("ip", "addr", "add", f"{HOST_IP}/24", "dev", HOST_IF)
    sh("ip", "link", "set", HOST_IF, "up")
    sh("ip", "netns", "exec", NS, "ip", "addr", "add", f"{NS_IP}/24", "dev", NS_IF)
    sh("ip", "netns", "exec", NS, "ip", "link", "set", NS_IF, "up")
    sh("ip", "netns", "exec", NS, "ip", "link", "set", "lo", "up")
    shape = ["root", "tbf", "rate", rate, "burst", "128kb", "latency", "100ms"]
    sh("tc", "qdisc", "add", "dev", HOST_IF, *shape)
    sh("ip", "netns", "exec", NS, "tc", "qdisc", "add", "dev", NS_IF, *shape)


def link_down():
    sh("ip", "link", "del", HOST_IF, check=False)
    sh("ip", "netns", "del", NS, check=False)


def observation():
    rng = np.random.default_rng(0)
    return {
        "observation/image": rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/wrist_image": rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/third_image": rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/state": np.zeros(8, np.float32),
        "prompt": "fold the towel",
    }


def start_upstream():
    import websockets
    import websockets.asyncio.server
    from openpi_client import msgpack_numpy

    ready = threading.Event()
    port = []
    reply = msgpack_numpy.packb({"actions": np.zeros((10, 8), np.float32), "policy_timing": {"infer_ms": 0.0}})
    metadata = msgpack_numpy.packb({})

    async def handler(ws):
        await ws.send(metadata)
        try:
            async for _ in ws:
                await ws.send(reply)
        except websockets.ConnectionClosed:
            pass

    async def main():
        async with websockets.asyncio.server.serve(handler, "0.0.0.0", 0, compression=None, max_size=None) as s:
            port.append(s.sockets[0].getsockname()[1])
            ready.set()
            await asyncio.Future()

    threading.Thread(target=lambda: asyncio.run(main()), daemon=True).start()
    ready.wait(10)
    return port[0]


def free_port():
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        return s.getsockname()[1]


def client_main(urls, requests):
    import websockets.sync.client
    from openpi_client import msgpack_numpy

    frame = msgpack_numpy.packb(observation())
    conns = {}
    for name, url in urls.items():
        ws = websockets.sync.client.connect(url, compression=None, max_size=None)
        ws.recv()
        conns[name] = ws
    times = {name: [] for name in urls}
    for _ in range(10):
        for ws in conns.values():
            ws.send(frame)
            ws.recv()
    for _ in range(0, requests, 20):
        for name, ws in conns.items():
            for _ in range(20):
                t0 = time.perf_counter()
                ws.send(frame)
                ws.recv()
                times[name].append((time.perf_counter() - t0) * 1e6)
    print(json.dumps({"frame_bytes": len(frame), "us": times}))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="build/bin/gazeprompt")
    ap.add_argument("--rate", default="1gbit", help="tc tbf rate of the link, each way")
    ap.add_argument("--requests", type=int, default=200, help="per mode")
    ap.add_argument("--client", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.client:
        client_main(json.loads(a.client), a.requests)
        return
    if os.geteuid() != 0:
        sys.exit("serve_link_bench: needs root (ip netns, tc)")
    link_up(a.rate)
    proxies = []
    try:
        up = start_upstream()
        urls = {"direct": f"ws://{HOST_IP}:{up}"}
        for mode, extra in [("proxy_none", []), ("proxy_none_store_and_forward", ["--store-and-forward"])]:
            port = free_port()
            p = subprocess.Popen(
                [a.bin, "serve", "--upstream", f"ws://127.0.0.1:{up}", "--host", "0.0.0.0", "--port", str(port),
                 "--head-key", "observation/image", "--cue", "none", "--threads", "2", *extra],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            proxies.append(p)
            for _ in range(100):
                try:
                    socket.create_connection(("127.0.0.1", port), 0.2).close()
                    break
                except OSError:
                    time.sleep(0.1)
            urls[mode] = f"ws://{HOST_IP}:{port}"
        out = sh("ip", "netns", "exec", NS, sys.executable, os.path.abspath(__file__), "--requests",
                 str(a.requests), "--client", json.dumps(urls))
        result = json.loads(out.stdout.strip().splitlines()[-1])
        direct = statistics.median(result["us"]["direct"])
        for mode, v in result["us"].items():
            med = statistics.median(v)
            print(json.dumps({"name": f"serve_link/roundtrip_{mode}", "unit": "us", "median": med, "min": min(v),
                              "n": len(v), "rate": a.rate, "frame_bytes": result["frame_bytes"],
                              "added_us_median": med - direct}))
    finally:
        for p in proxies:
            p.terminate()
            p.wait(10)
        link_down()


if __name__ == "__main__":
    main()

"""Proxy overhead with the real peers: openpi-client's WebsocketClientPolicy -> (gazeprompt
serve --cue none | directly) -> an upstream made of openpi-client's codec + websockets
(tests/serve/serve_peers.py). Three 224x224x3 uint8 images per request; direct and proxied
round trips are interleaved in blocks of 20 in the same run.

  GP_BIN_DIR=build/bin python bench/serve_ref.py [requests] [cue]

Prints one JSON line per measurement (median/min/max in microseconds)."""

import json
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests" / "serve"))
from openpi_client.websocket_client_policy import WebsocketClientPolicy  # noqa: E402

from serve_peers import Proxy, RecordingUpstream  # noqa: E402


def main():
    requests = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    cue = sys.argv[2] if len(sys.argv) > 2 else "none"
    rng = np.random.default_rng(0)
    obs = {k: rng.integers(0, 256, (224, 224, 3), dtype=np.uint8)
           for k in ("observation/image", "observation/wrist_image", "observation/extra_image")}
    obs["observation/state"] = np.zeros(8, np.float32)
    obs["prompt"] = "pick up the cup"
    up = RecordingUpstream(metadata={}, record=False,
                           respond=lambda o: {"actions": np.zeros((10, 8), np.float32),
                                              "policy_timing": {"infer_ms": 0.0}})
    proxy = Proxy(up.url, "observation/image", cue=cue)
    try:
        direct_client = WebsocketClientPolicy(host=up.url)
        proxy_client = WebsocketClientPolicy(host=proxy.url)
        for _ in range(20):
            direct_client.infer(obs)
            proxy_client.infer(obs)
        direct, via = [], []
        while len(direct) < requests:
            for client, out in ((direct_client, direct), (proxy_client, via)):
                for _ in range(20):
                    t0 = time.perf_counter()
                    client.infer(obs)
                    out.append((time.perf_counter() - t0) * 1e6)
    finally:
        proxy.close()
        up.close()
    med = lambda v: float(np.median(v))  # noqa: E731
    for name, v in (("serve_ref/roundtrip_direct", direct), (f"serve_ref/roundtrip_proxy_{cue}", via)):
        rec = {"name": name, "unit": "us", "median": med(v), "min": float(min(v)), "max": float(max(v)), "n": len(v)}
        if v is via:
            rec["added_us_median"] = med(via) - med(direct)
            rec["ratio_median"] = med(via) / med(direct)
        print(json.dumps(rec))


if __name__ == "__main__":
    main()

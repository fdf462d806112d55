"""Plant server fairness and memory: the delay of a one-vector request from one client while
another client's 3,000-vector request runs, with batches served in chunks (the default)
beside the same server taking each batch in one turn (the in-run baseline); and the memory
held after 64 requests with trajectories, against the cache bound.

Run: ``python bench/bench_remote.py [--repeats 5] [--vectors 3000] [--chunk 128]``
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from datetime import date

import numpy as np

from myodrive.fitting.remote import PlantServer, RemotePlant, ServerLimits
from myodrive.insect.data import default_data
from myodrive.insect.plant import SimulatedRobot

TOKEN = b"bench token, long enough"


def serve(plant: SimulatedRobot, limits: ServerLimits) -> PlantServer:
    server = PlantServer(plant, "127.0.0.1", 0, token=TOKEN, limits=limits)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def delays(plant: SimulatedRobot, chunk: int, vectors: int, repeats: int) -> dict[str, float]:
    """Median delay of the small request [s] and of the big one, over ``repeats``."""
    server = serve(plant, ServerLimits(chunk_vectors=chunk))
    one = RemotePlant(*server.address, timeout_s=300, token=TOKEN)
    two = RemotePlant(*server.address, timeout_s=300, token=TOKEN)
    space = plant.space
    rng = np.random.default_rng(0)
    small, big = [], []
    for r in range(repeats):
        batch = space.lower + (space.upper - space.lower) * rng.random((vectors, space.dimension))
        began = time.perf_counter()
        worker = threading.Thread(
            target=one.evaluate, args=(batch,), kwargs={"seeds": np.arange(vectors) + r * vectors}
        )
        worker.start()
        time.sleep(0.2)  # the big batch is under way (it takes seconds)
        asked = time.perf_counter()
        two.evaluate(space.initial, seeds=[r])
        small.append(time.perf_counter() - asked)
        worker.join()
        big.append(time.perf_counter() - began)
    server.shutdown()
    server.server_close()
    return {
        "small_s": float(np.median(small)),
        "small_max_s": max(small),
        "big_s": float(np.median(big)),
    }


def rss_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * 4096


def cache_memory(plant: SimulatedRobot, requests: int = 64) -> dict[str, float]:
    """Resident memory grown over ``requests`` one-vector requests with trajectories."""
    limits = ServerLimits()
    server = serve(plant, limits)
    client = RemotePlant(*server.address, timeout_s=300, token=TOKEN)
    client.evaluate(plant.space.initial, seeds=[0], trajectories=True)
    before = rss_bytes()
    for i in range(requests):
        client.evaluate(plant.space.initial, seeds=[i + 1], trajectories=True)
    grown = rss_bytes() - before
    cached = server.cached_bytes
    server.shutdown()
    server.server_close()
    mib = 2**20
    return {
        "rss_grown_mib": grown / mib,
        "cached_mib": cached / mib,
        "bound_mib": limits.cache_bytes / mib,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--vectors", type=int, default=3000)
    parser.add_argument("--chunk", type=int, default=ServerLimits().chunk_vectors)
    args = parser.parse_args()
    plant = SimulatedRobot(default_data(), reference="quarter")
    plant.evaluate(plant.space.initial, seeds=[0])  # compile
    result = {
        "date": date.today().isoformat(),
        "chunked": delays(plant, args.chunk, args.vectors, args.repeats),
        "one_turn_per_batch": delays(plant, 4096, args.vectors, args.repeats),
        "cache": cache_memory(plant),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

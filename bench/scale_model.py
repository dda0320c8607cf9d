#!/usr/bin/env python3
"""The cost model of docs/scale.md: projected wall times on a cluster from figures measured on
one machine. Usage: scale_model.py BENCH_SCALE.json [--cells docs/tables/full/cells]

Inputs, all measured except the network: the training rate of one 2-core machine and the
generation rate (`raygate bench scale --json`), the gradient volume (GA's 4,919,651 float
parameters, `raygate model --model ga`), the recorded cells' times (docs/tables/full/cells,
one thread each) and the frames per hard episode (from the bench's generation run). Assumed:
a ring allreduce moving 2(N-1)/N of the gradients over each link at the link's rate, plus
2(N-1) latencies of 20 us; no overlap of the allreduce with the backward pass."""
import argparse, glob, json, math, os

GRADIENT_BYTES = 4_919_651 * 4
LATENCY_S = 20e-6
TRAINING_SHARE = 0.875  # of a cell's time (docs/notes/2026-12-17-training-speed.md: 85-90%)


def allreduce_s(nodes, gbit):
    if nodes == 1:
        return 0.0
    return 2 * (nodes - 1) / nodes * GRADIENT_BYTES / (gbit * 1e9 / 8) + 2 * (nodes - 1) * LATENCY_S


def step_s(nodes, gbit, batch, node_rate):
    """One training step at global `batch` frames: each node's share, then the allreduce."""
    return math.ceil(batch / nodes) / node_rate + allreduce_s(nodes, gbit)


def table_minutes(nodes, gbit, cells, node_rate, batch, cores=2):
    """The table's cells as independent jobs: `cores` cells per machine at one thread each (as
    --jobs 2 --threads 1) while cells outnumber the slots; past that each cell trains data-parallel
    on nodes // len(cells) machines, its training part sped up by that step model."""
    slots = nodes * cores
    if slots <= len(cells):  # longest-processing-time-first onto the slots
        load = [0.0] * slots
        for t in sorted(cells, reverse=True):
            load[load.index(min(load))] += t
        return max(load)
    per_cell = max(1, nodes // len(cells))
    # One machine of 2 threads trains a cell about 1.8x faster than one thread (docs/experiments.md).
    one = max(cells) / 1.8
    speedup = step_s(1, gbit, batch, node_rate) / step_s(per_cell, gbit, batch, node_rate)
    return one * (1 - TRAINING_SHARE) + one * TRAINING_SHARE / speedup


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("bench")
    p.add_argument("--cells", default=os.path.join(os.path.dirname(__file__), "..", "docs", "tables", "full", "cells"))
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--batch", type=int, default=8, help="global batch of the table's training (the default)")
    a = p.parse_args()
    bench = json.load(open(a.bench))
    node_rate = bench["train"]["one_process"]["rate"]  # frames/s of one 2-core machine
    gen = bench["generate"]["one_process"]
    frames_per_episode = bench["generate"]["frames"] / bench["generate"]["episodes"]
    cells = []
    for f in sorted(glob.glob(os.path.join(a.cells, "*", "result.json"))):
        r = json.load(open(f))
        cells.append(r.get("cell", r)["wall_seconds"] / 60)
    cells = cells * a.seeds
    print(f"inputs: training {node_rate:.1f} frames/s per machine, generation {gen['rate']:.0f} frames/s per machine, "
          f"{frames_per_episode:.1f} frames per hard episode, {len(cells)} cells ({a.seeds} seeds) of "
          f"{min(cells):.0f}-{max(cells):.0f} min at one thread, gradients {GRADIENT_BYTES / 1e6:.1f} MB")
    print("| machines | link | allreduce per step | training efficiency at batch 32 | full table | 1M hard episodes |")
    print("|---|---|---|---|---|---|")
    for nodes in (1, 8, 64, 512):
        for gbit in (10, 100):
            # Past 32 machines a batch of 32 leaves some with no frame: the efficiency only falls.
            eff = step_s(1, gbit, 32, node_rate) / (nodes * step_s(nodes, gbit, 32, node_rate))
            gen_min = 1e6 * frames_per_episode / (nodes * gen["rate"]) / 60
            print(f"| {nodes} | {gbit} Gb/s | {1e3 * allreduce_s(nodes, gbit):.1f} ms | {eff:.2f} | "
                  f"{table_minutes(nodes, gbit, cells, node_rate, a.batch) / 60:.1f} h | {gen_min:.1f} min |")
            if nodes == 1:
                break


if __name__ == "__main__":
    main()

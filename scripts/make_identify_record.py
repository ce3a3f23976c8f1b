#!/usr/bin/env python
"""Simulate a closed-loop identification experiment and write its record as ``heli identify`` reads it.

The plant (1)-(4) (Table 1, or the Quanser rig with --plant quanser) under a PD on
the nominal model plus multisine excitation, a digital loop at --sample-time with
the input held, the encoders' whole counts plus noise
(heli_cli/identify/experiment.py). docs/identify.md.

    python scripts/make_identify_record.py rec.csv --seed 1
    python scripts/make_identify_record.py val.parquet --seed 2 --plant quanser --duration 30
    heli identify rec.csv --validate val.csv --out identified
"""

from __future__ import annotations

import argparse
from pathlib import Path

from heli_cli.identify.experiment import closed_loop_record
from heli_cli.model.plant import PlantParams
from heli_cli.model.quanser import AMPLIFIER_LIMITS, plant_params
from heli_cli.sinks.files import atomic_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the record to write: .csv or .parquet (a new file)")
    parser.add_argument("--plant", choices=("paper", "quanser"), default="paper")
    parser.add_argument("--duration", type=float, default=20.0, help="[s]")
    parser.add_argument("--sample-time", type=float, default=0.01, help="[s]")
    parser.add_argument("--seed", type=int, default=0, help="the multisines' phases and the encoder noise")
    args = parser.parse_args()
    if args.out.exists():
        parser.error(f"{args.out} exists: give a new file name")
    plant, limits = (PlantParams(), (24.0, 24.0)) if args.plant == "paper" else (plant_params(), AMPLIFIER_LIMITS)
    frame = closed_loop_record(plant, args.seed, duration=args.duration, sample_time=args.sample_time,
                               limits_v=limits)
    with atomic_path(args.out, "out") as tmp:
        if args.out.suffix.lower() in (".parquet", ".pq"):
            frame.to_parquet(tmp, index=False)
        else:
            frame.to_csv(tmp, index=False)
    print(f"record: {args.out} ({len(frame)} samples at {args.sample_time:g} s, plant {args.plant})")


if __name__ == "__main__":
    main()

"""Spec hashes and case ids pinned at the revision before the parameter registry (5d8a755).

A results directory resumes only while its spec hash and every case id stay the same, so
the parameter names, their canonical order in the hashes and their defaults must never
change. These values were computed at 5d8a755, before the registry (eelsweep.registry)
replaced the lists of parameters; every spec shipped in sweeps/ and a few built in code
(per-element lists, warm start, inline segments, dt = "auto", stopping, extrapolation, a
task with waypoints) must give them still.

Moved on purpose since: the 19 paper and optimisation specs that now run at the study
options (dt = "auto" and/or extrapolation; see benchmarks/NOTES.md), re-pinned with the
values the pre-registry code (s2-throughput's base) computes for the same files; then the
six steady paper studies (sweeps/paper/*.toml but the demos) moved to dt = "auto" once the
linear model's probe walked down to its order (benchmarks/NOTES.md), re-pinned with the
values of that revision.
"""

import logging
from pathlib import Path

import pytest

from eelsweep.optimize.spec import load_optimization_spec
from eelsweep.sensitivity.spec import load_sensitivity_spec
from eelsweep.sweep.spec import load_spec, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]

# fmt: off
PINNED = {
    "sweeps/actuator_degradation.toml": [
        "sweep",
        "b25f0df770f196d8",
        [
            "800bbc98bdf3a3b3",
            "f6a17a108e1a5bf4",
            "36b4edee2b53e236"
        ]
    ],
    "sweeps/eels/eel_like.toml": [
        "optimize",
        "24d692d8a762d22b"
    ],
    "sweeps/models_compare.toml": [
        "sweep",
        "9e822851d4e0dee7",
        [
            "db86691964179588",
            "f9be5c9cdaedbf1c",
            "5bc308ed5c73c932"
        ]
    ],
    "sweeps/optimize/amplitude_grid.toml": [
        "sweep",
        "85d537a53ae5caf0",
        [
            "cd6fcdf1db1a8bae",
            "c8f6e53f4fd411ef",
            "517f3b11b0aaa44d"
        ]
    ],
    "sweeps/optimize/amplitude_grid_fast.toml": [
        "sweep",
        "4f50bdc60c01d879",
        [
            "cd6fcdf1db1a8bae",
            "c8f6e53f4fd411ef",
            "517f3b11b0aaa44d"
        ]
    ],
    "sweeps/optimize/amplitude_ratios.toml": [
        "optimize",
        "42bcbd81b24e5462"
    ],
    "sweeps/optimize/amplitude_ratios_de_heavy.toml": [
        "optimize",
        "566966eb059ae617"
    ],
    "sweeps/optimize/quick.toml": [
        "optimize",
        "036573e68b573b10"
    ],
    "sweeps/optimize/robust_speed.toml": [
        "optimize",
        "62bc5e313c8bc4a1"
    ],
    "sweeps/optimize/slalom_gains.toml": [
        "optimize",
        "55acb401933083eb"
    ],
    "sweeps/optimize/speed_power_pareto.toml": [
        "optimize",
        "0febce013fd5551c"
    ],
    "sweeps/optimize/turning_offsets.toml": [
        "optimize",
        "1a50c6a0e0b5843d"
    ],
    "sweeps/paper/actuator_layouts.toml": [
        "sweep",
        "b31615bc1ee1067f",
        [
            "c767687309e0714d",
            "309234a23f800e39",
            "599f2bcfa902a07f"
        ]
    ],
    "sweeps/paper/amplitude_search.toml": [
        "sweep",
        "f6ed184bef35fda7",
        [
            "589894acc310c322",
            "9db8411439623a77",
            "910705792878eb9c"
        ]
    ],
    "sweeps/paper/degradation_designs.toml": [
        "sweep",
        "29dbe6f269d5c36a",
        [
            "5004d14b69f69fd2",
            "0bd647194479863c",
            "cde4991156bd6f71"
        ]
    ],
    "sweeps/paper/degradation_symmetric.toml": [
        "sweep",
        "79c7a5c37bfb2212",
        [
            "aa6860b76aff1d0b",
            "b2ad4b3e095106b1",
            "cde4991156bd6f71"
        ]
    ],
    "sweeps/paper/demo1.toml": [
        "sweep",
        "adf4b28b5c5357d5",
        [
            "0f87aaf6e0a3d4ab",
            "8f999f21866f512e",
            "3a90a78c001a6065"
        ]
    ],
    "sweeps/paper/demo2.toml": [
        "sweep",
        "c5463b83d286d231",
        [
            "52c010c5d6fdb9fd",
            "eccfafb36080e514",
            "f65c0af8594312bc"
        ]
    ],
    "sweeps/paper/designs.toml": [
        "sweep",
        "08ae09a8e3a501d0",
        [
            "a86367595b8b0416",
            "27dc597b08d977c6",
            "b8909af944dd748d"
        ]
    ],
    "sweeps/paper/offset_search.toml": [
        "sweep",
        "cc6fdd4a7e1cad7a",
        [
            "72d894e6628e74b2",
            "33d8e623406cf4ea",
            "ec40512439dd3d0b"
        ]
    ],
    "sweeps/paper/reduced/actuator_layouts.toml": [
        "sweep",
        "58f31d826d0d28fb",
        [
            "3125c1924cfffb09",
            "faec7a87f45ea5ae",
            "aa291e6712bdf827"
        ]
    ],
    "sweeps/paper/reduced/amplitude_search.toml": [
        "sweep",
        "975e91bfe0ad94ad",
        [
            "97aca7aff0c84532",
            "04afc298d8ce7b3c",
            "79f72014ddc5dfec"
        ]
    ],
    "sweeps/paper/reduced/degradation_designs.toml": [
        "sweep",
        "8061d9afc0b22fe3",
        [
            "29c8ca4cb58e2e84",
            "045404546c3e06ba",
            "1799978c1c5904f3"
        ]
    ],
    "sweeps/paper/reduced/degradation_symmetric.toml": [
        "sweep",
        "08f8bbdf39856eb2",
        [
            "bcb2c9b69a63ad57",
            "25723a5c6cafe4f3",
            "1799978c1c5904f3"
        ]
    ],
    "sweeps/paper/reduced/demo1.toml": [
        "sweep",
        "5989d0978828a722",
        [
            "22393515d5aea036",
            "04bb40e052a6016a",
            "ab0b688d878ad386"
        ]
    ],
    "sweeps/paper/reduced/demo2.toml": [
        "sweep",
        "46a33d9914b72d45",
        [
            "08b10a703ef76efa",
            "60640f74fcd1bf63",
            "d1774eec4a59a567"
        ]
    ],
    "sweeps/paper/reduced/designs.toml": [
        "sweep",
        "403b52a99474b1a0",
        [
            "ca5f2f25d903b53e",
            "16a81d2793001642",
            "44b4f5b8151d6116"
        ]
    ],
    "sweeps/paper/reduced/offset_search.toml": [
        "sweep",
        "486032433fa02821",
        [
            "b613918d12f33cba",
            "b7950e455cbf1a63",
            "d478ff031edb55bb"
        ]
    ],
    "sweeps/quickstart.toml": [
        "sweep",
        "5283ec35d667b0a7",
        [
            "3d88a911fc10f080",
            "b7a28eee49652d96",
            "3b26eb47b700e46d"
        ]
    ],
    "sweeps/sensitivity/ishigami.toml": [
        "sensitivity",
        "193c545d9084bad2"
    ],
    "sweeps/sensitivity/morris.toml": [
        "sensitivity",
        "fdc4eb9de40e61fb"
    ],
    "sweeps/slalom_gains.toml": [
        "sweep",
        "1cf4488f86668d81",
        [
            "3c648f9e2538ddd9",
            "74186ff4d2f61da9",
            "7e31cc3139ca405a"
        ]
    ],
    "sweeps/tasks/slalom_tune.toml": [
        "optimize",
        "dc98da9fbf037578"
    ],
    "sweeps/throughput.toml": [
        "sweep",
        "b7d1ff66953d8067",
        [
            "c9aceeff21a61204",
            "b52f7ad79ee0eebd",
            "370885294c783f38"
        ]
    ],
    "elements_segments_warm": [
        "sweep",
        "ed5849b108b4c2bf",
        [
            "5c875f02e0bb4081",
            "d6745bb9dbd66485",
            "923741fb3a264081",
            "7089d72700a6274e"
        ]
    ],
    "segments": [
        "sweep",
        "a34f440ff4e47c69",
        [
            "cd8686f219466bc8",
            "83f1088c48f59819"
        ]
    ],
    "auto_stop_extrapolate": [
        "sweep",
        "70440a7b1e25c137",
        [
            "323e416129789d43",
            "2f3e5c37c8d86ec7"
        ]
    ],
    "task_waypoints": [
        "sweep",
        "10a080ccc66106b0",
        [
            "fa1843ac755e9917",
            "d35e9701ee983b9b"
        ]
    ]
}
# fmt: on

CODE = {
    "elements_segments_warm": {
        "sweep": {"warm_start": "nearest"},
        "base": {
            "n_elements": 5,
            "n_actuators": 5,
            "duration": 2.0,
            "dt": 0.01,
            "gait": "paper",
            "element_added_mass_kg": [0.0, 0.1, 0.0, 0.2, 0.0],
            "metrics": {"min_time_s": 0.5},
        },
        "axes": [{"param": "c_o", "values": [0.0, 0.5]}, {"param": "A_2", "values": [1.0, 2.0]}],
    },
    "segments": {
        "base": {
            "n_elements": 5,
            "n_actuators": 5,
            "dt": 0.01,
            "duration": 3.0,
            "segments": [{"duration_s": 1.0, "c_a": 0.5}, {"duration_s": 2.0, "c_o": 0.5, "label": "turn"}],
            "metrics": {"min_time_s": 0.5},
        },
        "axes": [{"param": "frequency_hz", "values": [1.0, 1.5]}],
    },
    "auto_stop_extrapolate": {
        "base": {
            "n_elements": 5,
            "n_actuators": 5,
            "duration": 4.0,
            "dt": "auto",
            "model": "linear",
            "frame": "authors_published",
            "metrics": {"stop_when_steady": True, "extrapolate": True},
        },
        "axes": [{"param": "accuracy", "values": [0.01, 0.02]}],
    },
    "task_waypoints": {
        "base": {
            "n_elements": 5,
            "n_actuators": 5,
            "dt": 0.01,
            "task": "slalom",
            "fluid_density_kg_m3": 1010.0,
            "waypoints": [[1.0, 0.0], [2.0, 1.0]],
            "heading_kp": 1.5,
        },
        "axes": [{"param": "damping_zeta", "values": [0.5, 0.7]}],
    },
}


def test_every_shipped_spec_is_pinned():
    shipped = sorted(str(p.relative_to(ROOT)) for p in ROOT.glob("sweeps/**/*.toml"))
    assert shipped and set(shipped) <= set(PINNED), set(shipped) - set(PINNED)


@pytest.mark.parametrize("name", sorted(PINNED))
def test_spec_hash_and_case_ids_unchanged(name):
    logging.disable(logging.WARNING)  # the stiff-mode note of some specs
    try:
        kind, *want = PINNED[name]
        if kind == "optimize":
            assert load_optimization_spec(ROOT / name).hash == want[0]
        elif kind == "sensitivity":
            assert load_sensitivity_spec(ROOT / name).hash == want[0]
        else:
            spec = load_spec(ROOT / name) if name.endswith(".toml") else spec_from_dict(CODE[name])
            n = spec.n_cases
            indices = range(n) if name in CODE else sorted({0, n // 2, n - 1})
            assert [spec.hash, [spec.case(i).case_id for i in indices]] == want
    finally:
        logging.disable(logging.NOTSET)

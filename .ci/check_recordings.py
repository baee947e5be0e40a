"""Checks the recordings of the main command and of a small campaign with the real rerun SDK (rerun-sdk==0.36.3):
every expected entity path is present and carries component data."""
import sys
from pathlib import Path

import rerun.experimental as rx

EXPECTED = {
    "ci_campaign.campaign.rrd": [
        "/campaign/lqr_i_truth/trials",
        "/campaign/lqr_i_ukf/trials",
        "/curves/lqr_i_truth/X/rate",
        "/curves/lqr_i_ukf/combined/ci_low",
        "/initial/lqr_i_truth",
        "/report",
    ],
    "windy_hover.rrd": ["/plots/wind/x", "/plots/wind/z", "/plots/thrust/rotor_1/achieved"],
    "realistic_actuators.rrd": ["/plots/thrust/rotor_1/achieved", "/plots/thrust/rotor_1/value"],
    "hover.rrd": ["/world/engine/base_link", "/plots/position/Z"],
    "paper_case.rrd": [
        "/world/engine/base_link",
        "/world/engine/link_2",
        "/world/model/base_link",
        "/world/estimate/base_link",
        "/world/reference/base_link",
        "/world/trails/base",
        "/world/trails/end_effector",
        "/plots/position/X/truth",
        "/plots/position/X/estimate",
        "/plots/position/X/reference",
        "/plots/estimation_error/attitude/psi/plus_3_sigma",
        "/plots/joints/q2/truth",
        "/plots/joint_torque/joint_1/value",
        "/plots/thrust/rotor_1/value",
        "/plots/thrust/rotor_1/upper",
        "/plots/engine_vs_model/joints/q2",
        "/plots/nis",
        "/events",
    ],
}

# Views each recording's default layout (blueprint) must hold: (title, origin). Titles carry
# the units; the origins are where the data above lives.
VIEWS = {
    "paper_case.rrd": [
        ("world", "/world"),
        ("position [m]", "/plots/position"),
        ("attitude [°]", "/plots/attitude"),
        ("joints [°]", "/plots/joints"),
        ("position estimation error ±3σ [m]", "/plots/estimation_error/position"),
        ("attitude estimation error ±3σ [°]", "/plots/estimation_error/attitude"),
        ("joints estimation error ±3σ [°]", "/plots/estimation_error/joints"),
        ("rotor thrust [N]", "/plots/thrust"),
        ("joint torque [N·m]", "/plots/joint_torque"),
        ("events", "/events"),
    ],
    "windy_hover.rrd": [("wind [m/s]", "/plots/wind"), ("rotor thrust [N]", "/plots/thrust")],
    "hover.rrd": [
        ("world", "/world"),
        ("position [m]", "/plots/position"),
        ("rotor thrust [N]", "/plots/thrust"),
    ],
    "ci_campaign.campaign.rrd": [
        ("report", "/report"),
        ("initial positions", "/initial"),
        ("trials lqr_i / truth: offset size against study", "/campaign/lqr_i_truth"),
        ("success rate lqr_i / ukf", "/curves/lqr_i_ukf"),
    ],
}


def blueprint_views(reader) -> set:
    """(display name, space origin) of every view in the recording's blueprint."""
    views = {}
    for bp in reader.blueprints():
        for chunk in reader.store(store=bp).stream():
            if not chunk.entity_path.startswith("/view/"):
                continue
            batch = chunk.to_record_batch()
            for field in batch.schema.names:
                key = field.split(":")[-1]
                if key in ("display_name", "space_origin"):
                    values = [v for row in batch.column(field).to_pylist() if row for v in row]
                    if values:
                        views.setdefault(chunk.entity_path, {})[key] = values[-1]
    return {(v.get("display_name"), v.get("space_origin")) for v in views.values()}


def main(directory: str) -> int:
    failures = []
    for name, paths in EXPECTED.items():
        path = Path(directory) / name
        schema = rx.RrdReader(path).store().schema()
        present = set(schema.entity_paths())
        with_data = {c.entity_path for c in schema.component_columns()} if hasattr(schema, "component_columns") else present
        for p in paths:
            if p not in present:
                failures.append(f"{name}: entity {p} missing")
            elif p not in with_data:
                failures.append(f"{name}: entity {p} has no component data")
        if not rx.RrdReader(path).blueprints():
            failures.append(f"{name}: no default blueprint")
        if name in VIEWS:
            views = blueprint_views(rx.RrdReader(path))
            for view in VIEWS[name]:
                if view not in views:
                    failures.append(f"{name}: the blueprint has no view {view}")
                elif not any(p == view[1] or p.startswith(view[1] + "/") for p in with_data):
                    failures.append(f"{name}: view {view} shows no data")
        print(f"{name}: {len(present)} entity paths, {len(paths)} expected ones checked")
    for f in failures:
        print("FAIL", f)
    return 1 if failures else 0

if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

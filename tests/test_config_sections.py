"""The semantic rules' dataclasses are the config's sections: nested keys, the first release's flat keys
(moved, with a warning), derived fields, Literal options, and the rules the stage runs with."""

from __future__ import annotations

import dataclasses
import json
import warnings

import pytest

from data_schemas import topics as T
from scenevggt.config import ConfigDeprecationWarning, PipelineConfig, load_config
from scenevggt.diff.metadata import compare_metadata
from scenevggt.errors import ConfigError
from scenevggt.geometry.config import GeometryConfig
from scenevggt.memory.change_detector import DecayRules
from scenevggt.semantics.reid import ReidParams
from scenevggt.semantics.seats import SeatRule
from scenevggt.semantics.stage import SemanticStage
from scenevggt.semantics.tracking import TrackingParams

# The [semantics] keys of the first release that moved, at that release's defaults (from its written config).
FIRST_RELEASE_FLAT = {
    "grid_step_px": 16, "min_query_points": 8, "max_query_points": 4000, "track_conf_threshold": 0.1, "min_votes": 1,
    "reid_iou_threshold": 0.3, "reid_use_iou": True, "reid_containment_threshold": 0.6,
    "reid_containment_margin_m": 0.05, "reid_chamfer_threshold_m": 0.3, "reid_chamfer_mode": "mean",
    "reid_use_median": True, "eta": 0.1, "decay_unit": "frame", "depth_tolerance_m": 0.001, "tau_vis": 0.0,
    "tau_area": 0.0, "min_missable_fraction": 0.0003, "depth_tolerance_per_m": 0.01, "pose_sigma_m": 0.02,
    "pose_sigma_deg": 0.5, "min_absence_share": 0.4, "max_block_decay": 0.5, "untracked_counts_as_detection": True,
    "association_overlap": 0.25, "removed_epsilon": 1e-05, "moved_radius_m": 5.0,
    "seat_classes": ["chair", "couch", "bench"], "occupant_classes": ["person", "backpack", "handbag", "suitcase"],
    "occupant_fraction": 0.2, "seat_margin_m": 0.05, "seat_headroom_m": 1.0, "seat_contact_m": 0.1,
    "seat_contact_fraction": 0.5, "seat_occupant_min_confidence": 0.5, "seat_max_age_s": 2.0,
}


def write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_nested_sections_reach_the_rules_the_stage_runs_with(tmp_path):
    p = write(tmp_path, "[semantics.tracking]\ngrid_step_px = 12\n[semantics.reid]\nchamfer_threshold_m = 0.45\n"
                        'chamfer_mode = "min"\n[semantics.decay]\neta = 0.2\ndecay_unit = "block"\n'
                        "[semantics.seats]\nmargin_m = 0.07\nseat_classes = [\"bench\"]\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new keys warn about nothing
        c = load_config(p, sets=["semantics.seats.max_age_s=3.5", "semantics.min_mask_pixels=14",
                                 "semantics.box_quantile=0.05"])
    stage = SemanticStage(c.semantics, seed=0)
    assert stage._tracking.grid_step_px == 12
    assert (stage._reid.chamfer_threshold_m, stage._reid.chamfer_mode) == (0.45, "min")
    assert (stage._decay.eta, stage._decay.decay_unit) == (0.2, "block")
    assert (stage._seats.margin_m, stage._seats.seat_classes, stage._seats.max_age_s) == (0.07, ["bench"], 3.5)
    # the fields that follow a stage setting, by name: the moved floor is re-identification's reach
    assert stage._decay.min_moved_distance_m == 0.45
    assert stage._decay.min_missable_pixels == 14
    assert stage._seats.quantile == 0.05
    assert PipelineConfig.from_dict(c.to_dict()) == c


def test_every_rule_field_comes_from_its_own_key():
    """The first release repacked the config into the rules by position (17 arguments for DecayRules);
    here each field gets a distinct value through its key and must arrive under the same name."""
    config = PipelineConfig()
    sets, expected = [], {}
    derived = {path.split(".")[1] for path in config.semantics.DERIVED}
    for i, section in enumerate(("tracking", "reid", "decay", "seats")):
        for j, f in enumerate(dataclasses.fields(getattr(config.semantics, section))):
            default = getattr(getattr(config.semantics, section), f.name)
            if f.name in derived or isinstance(default, (str, list, tuple)) or default is None:
                continue
            if isinstance(default, bool):
                value = not default
            elif isinstance(default, int):
                value = default + 100 * i + j + 1
            else:
                value = round(0.5 + 0.01 * (10 * i + j), 4)  # in range for every share and tolerance
            sets.append(f"semantics.{section}.{f.name}={value}")
            expected[(section, f.name)] = value
    stage = SemanticStage(load_config(sets=sets).semantics, seed=0)
    rules = {"tracking": stage._tracking, "reid": stage._reid, "decay": stage._decay, "seats": stage._seats}
    got = {(section, name): getattr(rules[section], name) for section, name in expected}
    assert got == expected
    assert len(expected) >= 30


def test_default_rules_are_the_first_releases():
    """The values the first release's stage built (by position) from its defaults, written out by name."""
    stage = SemanticStage(PipelineConfig().semantics, seed=0)
    assert stage._tracking == TrackingParams(16, 8, 4000, 0.1, 1)
    assert stage._reid == ReidParams(iou_threshold=0.3, use_iou=True, containment_threshold=0.6,
                                     containment_margin_m=0.05, chamfer_threshold_m=0.3, chamfer_mode="mean")
    assert stage._decay == DecayRules(
        eta=0.1, decay_unit="frame", depth_tolerance_m=0.001, tau_vis=0.0, tau_area=0.0,
        untracked_counts_as_detection=True, association_overlap=0.25, removed_epsilon=1e-5, moved_radius_m=5.0,
        min_moved_distance_m=0.3, min_missable_pixels=10, min_missable_fraction=0.0003, depth_tolerance_per_m=0.01,
        pose_sigma_m=0.02, pose_sigma_deg=0.5, min_absence_share=0.4, max_block_decay=0.5)
    assert stage._seats == SeatRule(["chair", "couch", "bench"], ["person", "backpack", "handbag", "suitcase"], 0.2,
                                    0.05, 1.0, max_age_s=2.0, quantile=0.02, contact_m=0.1, contact_fraction=0.5,
                                    occupant_min_confidence=0.5)


@pytest.mark.parametrize("old, value, place, expected", [
    ("reid_chamfer_threshold_m", "0.45", ("reid", "chamfer_threshold_m"), 0.45),
    ("reid_use_median", "false", ("reid", "use_median"), False),
    ("seat_margin_m", "0.07", ("seats", "margin_m"), 0.07),
    ("seat_max_age_s", "3", ("seats", "max_age_s"), 3.0),
    ("eta", "0.2", ("decay", "eta"), 0.2),
    ("min_votes", "3", ("tracking", "min_votes"), 3),
])
def test_flat_keys_of_the_first_release_still_load_with_a_warning(tmp_path, old, value, place, expected):
    p = write(tmp_path, f"[semantics]\n{old} = {value}\n")
    with pytest.warns(ConfigDeprecationWarning, match=rf"{p}: config key semantics\.{old} is deprecated.*"
                                                      rf"use semantics\.{place[0]}\.{place[1]}"):
        c = load_config(p)
    assert getattr(getattr(c.semantics, place[0]), place[1]) == expected
    with pytest.warns(ConfigDeprecationWarning, match=rf"--set: config key semantics\.{old} is deprecated"):
        c = load_config(sets=[f"semantics.{old}={value}"])
    assert getattr(getattr(c.semantics, place[0]), place[1]) == expected


def test_a_first_release_written_config_reads_as_todays_defaults():
    old = PipelineConfig().to_dict()
    for section in ("tracking", "reid", "decay", "seats"):
        del old["semantics"][section]
    old["semantics"].update(FIRST_RELEASE_FLAT)
    with pytest.warns(ConfigDeprecationWarning) as caught:
        assert PipelineConfig.from_dict(old) == PipelineConfig()
    assert len(caught) == len(FIRST_RELEASE_FLAT)


def test_old_and_new_key_together_is_an_error(tmp_path):
    p = write(tmp_path, "[semantics]\neta = 0.2\n[semantics.decay]\neta = 0.3\n")
    with pytest.raises(ConfigError, match=rf"{p}: semantics\.eta and semantics\.decay\.eta are the same setting"):
        load_config(p)


@pytest.mark.parametrize("text, message", [
    ("[semantics.reid]\nchamfer_treshold_m = 0.3\n", r"semantics\.reid: unknown key 'chamfer_treshold_m'"),
    ("[semantics.decay]\nmin_moved_distance_m = 0.5\n",
     r"semantics\.decay\.min_moved_distance_m is not a setting of its own: it follows semantics\.reid\."
     r"chamfer_threshold_m"),
    ('[semantics.reid]\nchamfer_mode = "max"\n', r"semantics\.reid\.chamfer_mode must be one of 'mean', 'min', "
                                                r"got 'max'"),
    ('[semantics.decay]\ndecay_unit = "hour"\n', r"semantics\.decay\.decay_unit must be one of 'frame', 'block'"),
    ('[geometry]\nccma_kernel = "gauss"\n', r"geometry\.ccma_kernel must be one of 'hanning', 'pascal', 'uniform'"),
    ("[semantics]\nreid = 0.3\n", r"semantics\.reid: expected a table, got 0.3"),
])
def test_bad_keys_and_options_name_the_file_and_the_key(tmp_path, text, message):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(p)
    assert str(info.value).startswith(f"{p}: ")


def test_wrong_options_in_flags_and_in_code():
    with pytest.raises(ConfigError, match="semantics.segmenter must be one of 'none', 'recorded', 'yolo', got 'sam'"):
        load_config(sets=["semantics.segmenter=sam"])
    with pytest.raises(ConfigError, match="semantics.seats.quantile is not a setting of its own"):
        load_config(sets=["semantics.seats.quantile=0.1"])
    with pytest.raises(ConfigError, match="alignment must be one of 'reference', 'robust', got 'icp'"):
        GeometryConfig(alignment="icp")


def test_written_config_leaves_derived_fields_out():
    semantics = PipelineConfig().to_dict()["semantics"]
    assert "min_moved_distance_m" not in semantics["decay"] and "min_missable_pixels" not in semantics["decay"]
    assert "quantile" not in semantics["seats"]
    assert semantics["decay"]["pose_sigma_m"] == 0.02 and semantics["reid"]["chamfer_threshold_m"] == 0.3
    semantics["decay"]["min_moved_distance_m"] = 0.5
    with pytest.raises(ConfigError, match=r"^out\.mcap: semantics\.decay\.min_moved_distance_m is not a setting"):
        PipelineConfig.from_dict({"semantics": semantics}, where="out.mcap")


def test_diff_reads_a_first_release_config_in_todays_layout():
    old = PipelineConfig().to_dict()
    for section in ("tracking", "reid", "decay", "seats"):
        del old["semantics"][section]
    old["semantics"].update(FIRST_RELEASE_FLAT, eta=0.2)
    new = PipelineConfig()

    def record(config_json):
        return {T.REPLAY_METADATA: {"config": config_json}}

    differences = compare_metadata(record(json.dumps(old)), record(new.to_json()))
    families = [["chair", "couch"], ["backpack", "handbag"]]
    assert differences == [("config.semantics.decay.eta", 0.2, 0.1),
                           # new in the written config since the first release:
                           ("config.semantics.decay.families", None, families),
                           ("config.semantics.reid.drift_deg_per_deg", None, 0.02),
                           ("config.semantics.reid.drift_per_m", None, 0.02),
                           ("config.semantics.reid.families", None, families),
                           ("config.semantics.seats.min_height_fraction", None, 0.3),
                           ("config.semantics.seats.require_seen_top", None, True),
                           ("config.semantics.seats.top_inner_fraction", None, 0.5),
                           ("config.semantics.seats.top_layer_m", None, 0.05),
                           ("config.semantics.seats.top_max_tilt_deg", None, 35.0),
                           ("config.semantics.seats.top_min_extent_m", None, 0.08),
                           ("config.semantics.seats.top_min_points", None, 15),
                           ("config.semantics.seats.top_min_seen", None, 3),
                           ("config.semantics.seats.top_plane_m", None, 0.02),
                           ("config.semantics.seats.top_samples", None, 3),
                           ("config.semantics.seats.top_visible_share", None, 0.5),
                           ("config.semantics.tracking.families", None, families)]


def test_the_cli_prints_a_moved_key_as_one_warning_line(tmp_path, capsys):
    from scenevggt.cli import main

    rc = main(["replay", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "out.mcap"), "--set", "semantics.eta=0.2"])
    err = capsys.readouterr().err.splitlines()
    assert rc == 2
    assert err[0] == ("scenevggt replay: warning: --set: config key semantics.eta is deprecated and goes in the next "
                      "release; use semantics.decay.eta ([semantics.decay] eta)")
    assert err[1].startswith("scenevggt replay: error: ") and "missing.mcap" in err[1]

"""The public settings: few, read from TOML files, checked, and in force where they say."""

from __future__ import annotations

import shutil
import tomllib

import numpy as np
import pytest

from latte.cli import main
from latte.settings import PUBLIC, RECORDING_SETTINGS, Settings, SettingsError, count_public, load_settings


def test_there_are_at_most_thirty_public_settings_and_each_names_a_real_field():
    assert count_public() <= 30
    defaults = Settings().public()
    assert set(defaults) == set(PUBLIC) and all(set(defaults[g]) == set(PUBLIC[g]) for g in PUBLIC)


def test_latte_settings_prints_toml_that_reads_back_as_the_same_settings(tmp_path, capsys):
    assert main(["settings"]) == 0
    printed = capsys.readouterr().out
    (tmp_path / "all.toml").write_text(printed)
    again = load_settings(tmp_path / "all.toml")
    assert again.public() == Settings().public()
    assert tomllib.loads(printed)["oneclick"]["pick_radius"] == Settings().oneclick.pick_radius


def test_a_file_sets_what_it_names_and_leaves_the_rest(tmp_path):
    (tmp_path / "s.toml").write_text('[oneclick]\npick_radius = 1\n[sensor]\ntraffic_side = "left"\n'
                                     '[classes]\nsize_priors = { Car = [4.6, 1.8, 1.5] }\n'
                                     '[tracking]\nmax_speed = { Car = 40 }\n[ground]\nring_edges = [15, 30]\n')
    s = load_settings(tmp_path / "s.toml")
    assert s.oneclick.pick_radius == 1.0 and isinstance(s.oneclick.pick_radius, float)
    assert s.oneclick.traffic_side == "left"
    assert s.oneclick.size_priors["Car"] == (4.6, 1.8, 1.5) and s.oneclick.size_priors["Van"] == (5.1, 1.9, 2.2)
    assert s.tracking.oneclick == s.oneclick  # tracking's re-fit fits with them too
    assert s.tracking.max_speed["Car"] == 40.0 and s.tracking.max_speed["Pedestrian"] == 3.0
    assert s.ground.ring_edges == (15.0, 30.0) and s.ground.n_segments == 3 * s.ground.sectors
    assert s.changed["oneclick.pick_radius"] == str(tmp_path / "s.toml") and "oneclick.eps" not in s.changed
    assert s.oneclick.eps == Settings().oneclick.eps


@pytest.mark.parametrize("text, says", [
    ("[oneclik]\npick_radius = 1\n", "unknown group [oneclik]"),
    ("[oneclick]\nbeam_gap = 1\n", "unknown setting 'beam_gap' in [oneclick]"),
    ('[oneclick]\npick_radius = "far"\n', "oneclick.pick_radius must be a number"),
    ("[oneclick]\npick_radius = true\n", "oneclick.pick_radius must be a number"),
    ("[oneclick]\npick_radius = nan\n", "must be finite"),
    ("[oneclick]\npick_radius = -1\n", "not negative"),
    ("[oneclick]\nmax_points = 1.5\n", "oneclick.max_points must be a whole number"),
    ('[sensor]\ntraffic_side = "middle"\n', "traffic_side must be one of right, left"),
    ("[ground]\nring_edges = [30, 10]\n", "ring_edges must increase"),
    ("[classes]\nsize_priors = { Car = [4, 2] }\n", "size_priors.Car must be [length, width, height]"),
    ("[classes]\nsize_priors = { Car = [4, 0, 1.5] }\n", "must be positive"),
    ("oneclick = 3\n", "[oneclick] must be a table"),
    ("[oneclick\n", "is not a TOML file"),
])
def test_a_bad_settings_file_is_refused_naming_what_is_wrong(tmp_path, text, says):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SettingsError) as caught:
        load_settings(path)
    assert says in str(caught.value) and str(path) in str(caught.value)


def test_a_missing_settings_file_is_said_and_the_command_exits_2(tmp_path, capsys):
    with pytest.raises(SettingsError, match="cannot read the settings file"):
        load_settings(tmp_path / "none.toml")
    assert main(["settings", "--config", str(tmp_path / "none.toml")]) == 2
    assert "cannot read the settings file" in capsys.readouterr().err


def test_a_recording_s_own_settings_go_over_the_file_for_that_recording_only(synthetic_root, tmp_path):
    from app import create_app

    data = tmp_path / "data"
    shutil.copytree(synthetic_root, data)
    (tmp_path / "all.toml").write_text("[proposals]\nmax_range = 25\n[oneclick]\npick_radius = 0.9\n")
    app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                      "SETTINGS_FILE": str(tmp_path / "all.toml")})
    state = app.extensions["latte"]
    (seq_id, seq), = state.dataset.sequences.items()
    assert state.settings_of(seq_id).proposals.max_range == 25.0
    (seq.root / RECORDING_SETTINGS).write_text("[proposals]\nmax_range = 12\n")
    app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                      "SETTINGS_FILE": str(tmp_path / "all.toml")})
    settings = app.extensions["latte"].settings_of(seq_id)
    assert settings.proposals.max_range == 12.0 and settings.oneclick.pick_radius == 0.9
    assert settings.sources == (str(tmp_path / "all.toml"), str(seq.root / RECORDING_SETTINGS))
    # ...and in force: the frame's one-click config and the proposals the route gives
    client = app.test_client()
    frame = seq.frames[0].frame_id
    assert app.extensions["latte"].frames.get(seq.frames[0]).frame.index.config.pick_radius == 0.9
    boxes = client.post(f"/api/frames/{seq_id}/{frame}/propose", json={}).get_json()["boxes"]
    assert boxes and all(np.hypot(*b["center"][:2]) <= 12.0 + 3.0 for b in boxes)
    (seq.root / RECORDING_SETTINGS).write_text("[proposals]\nmax_range = 'far'\n")
    with pytest.raises(SettingsError, match="max_range must be a number"):
        create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(tmp_path / "ann")})


def test_a_recording_s_frame_period_is_measured_from_its_timestamps_unless_a_file_sets_it(synthetic_root, tmp_path):
    from latte.dataset import Dataset

    data = tmp_path / "data"
    shutil.copytree(synthetic_root, data)
    seq = next(iter(Dataset.discover(data).sequences.values()))
    assert Settings().for_recording(seq.root).tracking.frame_period == 0.1  # no timestamps: 10 Hz
    stamps = seq.root / "velodyne_points" / "timestamps.txt"
    stamps.write_text("".join(f"2011-09-26 13:02:25.{50_000_000 * k + 1_000:09d}\n" for k in range(len(seq.frames))))
    measured = Settings().for_recording(seq.root)
    assert measured.tracking.frame_period == pytest.approx(0.05, abs=1e-6)
    assert measured.changed["sensor.frame_period"].endswith("timestamps.txt (measured)")
    (tmp_path / "s.toml").write_text("[sensor]\nframe_period = 0.2\n")
    assert load_settings(tmp_path / "s.toml").for_recording(seq.root).tracking.frame_period == 0.2  # said wins
    stamps.write_text("not a time\n")
    assert Settings().for_recording(seq.root).tracking.frame_period == 0.1

"""The public settings: about two dozen, in a few groups, read from TOML files.

Everything that describes the sensor is measured from the recording (:mod:`latte.sensor`);
the rest of the library's thresholds are internal.  What a user may want to set is here,
each with the config field it sets:

    [sensor]     traffic_side, frame_period
    [ground]     ground_threshold, fit_threshold, max_tilt_deg, ring_edges
    [oneclick]   pick_radius, snap_radius, eps, eps_per_metre, max_points, max_extent, min_object_top
    [proposals]  max_range, min_score, max_height, learned_score
    [tracking]   history_frames, revive_frames, max_refit_shift, associate_distance, new_object_points,
                 max_speed (a table: class = m/s)
    [classes]    size_priors (a table: class = [length, width, height] in metres),
                 attributes (a table: class = [names of the free flags its boxes can carry])

The frame period is measured where a recording has timestamps (KITTI raw's
``velodyne_points/timestamps.txt``) and no settings file sets it; else it is 0.1 s (10 Hz).
A settings file (``latte serve --config FILE``, the library's commands take it too) overrides
the defaults; a recording's own ``latte.toml`` beside its frames overrides both for that
recording.  ``latte settings`` prints the settings in force and where each came from.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from latte.ground import GroundConfig
from latte.labels.attributes import MAX_FLAG_CHARS, MAX_FLAGS
from latte.labels.config import LabelConfig
from latte.oneclick import OneClickConfig
from latte.proposals import ProposalConfig
from latte.sensor import frame_period
from latte.tracking.config import TrackingConfig

RECORDING_SETTINGS = "latte.toml"  # a recording's own settings file, in its folder

# group -> key -> (the config it sets, its field there)
PUBLIC: dict[str, dict[str, tuple[str, str]]] = {
    "sensor": {"traffic_side": ("oneclick", "traffic_side"), "frame_period": ("tracking", "frame_period")},
    "ground": {k: ("ground", k) for k in ("ground_threshold", "fit_threshold", "max_tilt_deg", "ring_edges")},
    "oneclick": {k: ("oneclick", k) for k in ("pick_radius", "snap_radius", "eps", "eps_per_metre", "max_points",
                                               "max_extent", "min_object_top")},
    "proposals": {k: ("proposals", k) for k in ("max_range", "min_score", "max_height", "learned_score")},
    "tracking": {k: ("tracking", k) for k in ("history_frames", "revive_frames", "max_refit_shift",
                                               "associate_distance", "new_object_points", "max_speed")},
    "classes": {"size_priors": ("oneclick", "size_priors"), "attributes": ("labels", "attributes"),
                "point_labels": ("labels", "point_labels"), "class_labels": ("labels", "class_labels"),
                "ground_label": ("labels", "ground_label")},
}
CHOICES = {"traffic_side": ("right", "left")}


class SettingsError(ValueError):
    """A settings file that cannot be used; the message names the file and the setting."""


@dataclass(frozen=True)
class Settings:
    """The configs the settings make, and the files they were read from, in order."""

    ground: GroundConfig = field(default_factory=GroundConfig)
    oneclick: OneClickConfig = field(default_factory=OneClickConfig)
    proposals: ProposalConfig = field(default_factory=ProposalConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    sources: tuple[str, ...] = ()
    changed: dict[str, str] = field(default_factory=dict)  # "group.key" -> the file that set it
    labels: LabelConfig = field(default_factory=LabelConfig)

    def with_file(self, path: Path) -> Settings:
        """These settings with a TOML file's over them; SettingsError naming what is wrong."""
        path = Path(path)
        try:
            doc = tomllib.loads(path.read_text())
        except OSError as exc:
            raise SettingsError(f"cannot read the settings file {path}: {exc.strerror or exc}") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise SettingsError(f"{path} is not a TOML file: {exc}") from None
        return self.with_values(doc, str(path))

    def with_values(self, doc: dict, source: str) -> Settings:
        """These settings with ``{group: {key: value}}`` over them (``source`` names where from)."""
        configs = {"ground": self.ground, "oneclick": self.oneclick, "proposals": self.proposals,
                   "tracking": self.tracking, "labels": self.labels}
        changed = dict(self.changed)
        for group, values in doc.items():
            if group not in PUBLIC:
                raise SettingsError(f"{source}: unknown group [{group}]; the groups are {', '.join(PUBLIC)}")
            if not isinstance(values, dict):
                raise SettingsError(f"{source}: [{group}] must be a table of settings")
            for key, value in values.items():
                if key not in PUBLIC[group]:
                    raise SettingsError(f"{source}: unknown setting {key!r} in [{group}]; the settings there are "
                                        f"{', '.join(PUBLIC[group])}")
                target, name = PUBLIC[group][key]
                current = getattr(configs[target], name)
                checked = _checked(value, current, f"{group}.{key}", source)
                try:
                    configs[target] = replace(configs[target], **{name: checked})
                except ValueError as exc:  # a config's own check (GroundConfig's ring edges)
                    raise SettingsError(f"{source}: {group}.{key}: {exc}") from None
                changed[f"{group}.{key}"] = source
        try:
            configs["labels"].check()
        except ValueError as exc:
            raise SettingsError(f"{source}: [classes]: {exc}") from None
        # Tracking's re-fit is a one-click fit: it sees the one-click settings too
        tracking = replace(configs["tracking"], oneclick=configs["oneclick"])
        return Settings(configs["ground"], configs["oneclick"], configs["proposals"], tracking,
                        (*self.sources, source), changed, configs["labels"])

    def with_priors(self, priors: dict[str, tuple[float, float, float]]) -> Settings:
        """These settings with ``priors`` as the classes' size priors (a project's learned ones:
        :mod:`latte.learning`), for one-click and tracking's re-fit alike."""
        if priors == self.oneclick.size_priors:
            return self
        oneclick = replace(self.oneclick, size_priors=dict(priors))
        return replace(self, oneclick=oneclick, tracking=replace(self.tracking, oneclick=oneclick))

    def for_recording(self, root: Path) -> Settings:
        """These settings with the recording's own ``latte.toml`` over them, where it has one, and its
        frame period measured from its timestamps where it has them and no file set one."""
        own = Path(root) / RECORDING_SETTINGS
        settings = self.with_file(own) if own.is_file() else self
        measured = frame_period(root) if "sensor.frame_period" not in settings.changed else None
        if measured is None:
            return settings
        period, path = measured
        return replace(settings, tracking=replace(settings.tracking, frame_period=period),
                       changed={**settings.changed, "sensor.frame_period": f"{path} (measured)"})

    def public(self) -> dict[str, dict]:
        """``{group: {key: value}}``: every public setting as it stands (lists for tuples)."""
        configs = {"ground": self.ground, "oneclick": self.oneclick, "proposals": self.proposals,
                   "tracking": self.tracking, "labels": self.labels}
        out = {}
        for group, keys in PUBLIC.items():
            out[group] = {}
            for key, (target, name) in keys.items():
                value = getattr(configs[target], name)
                if key == "point_labels":  # id = [name, red, green, blue], as a file gives it
                    value = {str(k): [n, *c] for k, (n, c) in value.items()}
                elif isinstance(value, dict):
                    value = {k: list(v) if isinstance(v, tuple) else v for k, v in value.items()}
                out[group][key] = list(value) if isinstance(value, tuple) else value
        return out


def _number(value, what: str, source: str, whole: bool = False) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (whole and not isinstance(value, int)):
        kind = "a whole number" if whole else "a number"
        raise SettingsError(f"{source}: {what} must be {kind}, got {value!r:.40}")
    if not math.isfinite(value) or value < 0:
        raise SettingsError(f"{source}: {what} must be finite and not negative, got {value!r}")
    return value


def _checked(value, current, what: str, source: str):
    """``value`` as the setting's type (the type of its ``current`` value), or SettingsError."""
    if isinstance(current, str):
        choices = CHOICES.get(what.split(".")[-1])
        if not isinstance(value, str) or (choices and value not in choices):
            raise SettingsError(f"{source}: {what} must be one of {', '.join(choices or ())}, got {value!r:.40}")
        return value
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise SettingsError(f"{source}: {what} must be true or false, got {value!r:.40}")
        return value
    if isinstance(current, int):
        return _number(value, what, source, whole=True)
    if isinstance(current, float):
        return float(_number(value, what, source))
    if isinstance(current, tuple):
        if not isinstance(value, list):
            raise SettingsError(f"{source}: {what} must be a list of numbers, got {value!r:.40}")
        return tuple(float(_number(v, what, source)) for v in value)
    if what == "classes.point_labels":
        return _label_set_table(value, what, source)
    if what == "classes.class_labels":
        if not isinstance(value, dict):
            raise SettingsError(f"{source}: {what} must be a table (class = label id), got {value!r:.40}")
        return {**current, **{cls: int(_number(v, f"{what}.{cls}", source, whole=True)) for cls, v in value.items()}}
    if isinstance(current, dict):
        if not isinstance(value, dict):
            raise SettingsError(f"{source}: {what} must be a table (class = value), got {value!r:.40}")
        merged = dict(current)
        if any(isinstance(v, tuple) and v and isinstance(v[0], str) for v in current.values()):
            return _names_table(value, merged, what, source)
        for cls, v in value.items():
            sample = next(iter(current.values()))
            if isinstance(sample, tuple):
                if not isinstance(v, list) or len(v) != len(sample):
                    raise SettingsError(f"{source}: {what}.{cls} must be [length, width, height], got {v!r:.40}")
                sizes = tuple(float(_number(x, f"{what}.{cls}", source)) for x in v)
                if min(sizes) <= 0:
                    raise SettingsError(f"{source}: {what}.{cls} must be positive sizes, got {v!r:.40}")
                merged[cls] = sizes
            else:
                merged[cls] = float(_number(v, f"{what}.{cls}", source))
        return merged
    raise SettingsError(f"{source}: {what} cannot be set from a file")  # pragma: no cover - PUBLIC names none


def _label_set_table(value, what: str, source: str) -> dict:
    """A point label set, ``id = [name, red, green, blue]`` each: it replaces the default set whole."""
    if not isinstance(value, dict) or not value:
        raise SettingsError(f"{source}: {what} must be a table of id = [name, red, green, blue], got {value!r:.40}")
    out = {}
    for key, entry in value.items():
        if not str(key).isdigit() or int(key) > 0xFFFF:
            raise SettingsError(f"{source}: {what}: {key!r:.20} is not a label id (0-65535)")
        ok = (isinstance(entry, list) and len(entry) == 4 and isinstance(entry[0], str) and 0 < len(entry[0]) <= 40
              and all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in entry[1:]))
        if not ok:
            raise SettingsError(f"{source}: {what}.{key} must be [name, red, green, blue] (0-255), got {entry!r:.60}")
        out[int(key)] = (entry[0], tuple(entry[1:]))
    return out


def _names_table(value: dict, merged: dict, what: str, source: str) -> dict:
    """A table of class = [names] (the classes' attribute flags) over ``merged``."""
    for cls, v in value.items():
        if not isinstance(v, list) or len(v) > MAX_FLAGS or not all(
                isinstance(n, str) and 0 < len(n) <= MAX_FLAG_CHARS and "," not in n for n in v):
            raise SettingsError(f"{source}: {what}.{cls} must be a list of at most {MAX_FLAGS} names "
                                f"(1-{MAX_FLAG_CHARS} characters, no commas), got {v!r:.60}")
        merged[cls] = tuple(dict.fromkeys(v))
    return merged


def load_settings(path: Path | None = None) -> Settings:
    """The defaults, with the settings file at ``path`` over them where one is given."""
    settings = Settings()
    return settings.with_file(path) if path is not None else settings


def count_public() -> int:
    """How many public settings there are."""
    return sum(len(keys) for keys in PUBLIC.values())


def config_fields() -> int:
    """How many fields the internal configs have, for comparison (the settings' docs say it)."""
    return sum(len(fields(c)) for c in (GroundConfig, OneClickConfig, ProposalConfig, TrackingConfig))

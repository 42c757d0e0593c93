"""``latte learn``: what the tool learned from the boxes checked in a project (its annotations folder)."""

from __future__ import annotations

import argparse
from pathlib import Path


def saved_sequences(root: Path) -> list[str]:
    """The sequences an annotations folder holds saved frames of (its folders with a frame file)."""
    if not root.is_dir():
        raise ValueError(f"no annotations folder at {root}")
    return sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")
                  and any(f.name != "tracks.json" for f in p.glob("*.json")))


def cmd_learn(args: argparse.Namespace) -> int:
    """Learn from every saved frame of the project: print the size priors with their sources, and what the
    proposals learned (the annotator's verdicts, the model's cross-validated accuracy)."""
    from latte.learning import PriorLearner
    from latte.oneclick import SIZE_PRIORS
    from latte.settings import load_settings
    from latte.store import AnnotationStore

    root = Path(args.annotations)
    sequences = saved_sequences(root)
    learner = PriorLearner(AnnotationStore(root), lambda: sequences)
    learner.refresh()
    defaults = load_settings(args.config).oneclick.size_priors if args.config else SIZE_PRIORS
    print(f"{root}: {len(sequences)} sequence(s) with saved frames; a class's size is learned from "
          f"{learner.min_objects} checked objects (verified, drawn or imported boxes; a track counts once)")
    print(f"  {'class':<15}{'in force (l x w x h, m)':<26}{'from':<34}{'learned ± spread':<34}")
    for label, row in learner.table(defaults).items():
        if row["size"] is None and row["learned"] is None:
            continue
        size = " x ".join(f"{v:.2f}" for v in row["size"]) if row["size"] else "(none)"
        learned = row["learned"]
        if row["source"] == "learned":
            source = f"learned from {learned['objects']} objects ({learned['boxes']} boxes)"
        elif learned:
            source = "default (set back in the page)"
        else:
            source = f"default ({row['objects']} of {row['min_objects']} objects)"
        spread = (" x ".join(f"{v:.2f}" for v in learned["size"]) + " ± "
                  + " x ".join(f"{v:.2f}" for v in learned["spread"])) if learned else ""
        print(f"  {label:<15}{size:<26}{source:<34}{spread}")
    _print_proposals(root, sequences)
    return 0


def _print_proposals(root: Path, sequences: list[str]) -> None:
    """What the proposals learned: the annotator's verdicts and the model's cross-validated accuracy."""
    from latte.learning.proposals import ProposalLearner
    from latte.store import AnnotationStore

    learner = ProposalLearner(AnnotationStore(root), lambda: sequences, background=False)
    learner.refresh()
    kept, deleted = learner.counts
    print(f"proposals: {kept} kept and {deleted} deleted by the annotator (of those the tool remembers offering)")
    if not (kept and deleted):
        print("  the rules' scores stand: nothing is learned until proposals were both kept and deleted")
        return
    accuracy, rules = learner.accuracies  # measured as the model was trained
    if accuracy is None:
        print("  too few of each to cross-validate a model: the rules' scores stand")
        return
    print(f"  a model tells kept from deleted {accuracy:.1%} right by 5-fold cross-validation, the rules' score "
          f"{rules:.1%}: it has weight {learner.weight:.2f} in the proposals' scores")

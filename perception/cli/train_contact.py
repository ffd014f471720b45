"""``chargehand train-contact``: train the insertion gate (RBF SVM on eq. (8) features)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from perception.cli.common import EXIT_OK, PerceptionCommand, check_output_path
from perception.errors import InvalidInput

# perception.contact (scikit-learn, skops) is imported where it is used, so that building the
# `chargehand` parser (e.g. `chargehand --help`) does not pay ~1 s for it.


class TrainContactCommand(PerceptionCommand):
    """Train the contact classifier from recorded wrenches and save it as a skops file."""

    name = "train-contact"
    help = "train the insertion-gate SVM from labelled wrenches (CSV) and save a .skops model"
    description = (
        "Train the contact-state classifier (RBF SVM, sigma 1, on the eq. (8) features of\n"
        "Fx, Fy, Mx, My) from a CSV with columns Fx,Fy,Fz,Mx,My,Mz,label (N, N m; label 1 advance,\n"
        "0 jammed), report stratified k-fold accuracy and the confusion matrix, and save the model.\n\n"
        "examples:\n"
        "  chargehand train-contact --csv insertions.csv -o contact.skops\n"
        "  chargehand train-contact --csv insertions.csv --sigma 0.7 --C 3 --folds 10 -o contact.skops\n\n"
        "exit codes: 0 trained, 2 invalid input"
    )

    def configure(self, parser: argparse.ArgumentParser) -> None:
        self.configure_source(parser)
        parser.add_argument("-o", "--output", type=Path, required=True, help="model file to write (.skops)")
        parser.add_argument("--sigma", type=float, default=1.0, help="RBF width (gamma = 1/(2 sigma^2)), default 1")
        parser.add_argument("--C", type=float, default=None, help=self.penalty_help)
        parser.add_argument("--folds", type=int, default=5, help="cross-validation folds, default 5")
        parser.add_argument("--seed", type=int, default=0,
                            help="seed of the fold split (and of a simulated data source), default 0")

    #: help of ``--C``; a subclass whose data source wants another default says so here
    penalty_help = "SVM penalty, default 1"

    def default_penalty(self, args: argparse.Namespace) -> float:
        """``C`` when ``--C`` is not given (1; a subclass may choose per data source)."""
        return 1.0

    def configure_source(self, parser: argparse.ArgumentParser) -> None:
        """Options naming the training data (a subclass may add e.g. ``--sim``)."""
        parser.add_argument("--csv", type=Path, help="labelled wrenches: Fx,Fy,Fz,Mx,My,Mz,label")

    def collect(self, args: argparse.Namespace) -> tuple[NDArray[Any], ...]:
        """Wrenches (N, 6), labels (N,) and optionally a group per sample (N,) for grouped
        cross-validation; override to take them from elsewhere."""
        from perception.contact.training import load_contact_csv

        if args.csv is None:
            raise InvalidInput("--csv is required")
        return load_contact_csv(args.csv)

    def execute(self, args: argparse.Namespace) -> int:
        penalty = args.C if args.C is not None else self.default_penalty(args)
        if not args.sigma > 0 or not penalty > 0 or args.folds < 2:
            raise InvalidInput(f"--sigma and --C must be positive and --folds at least 2 "
                               f"(got {args.sigma}, {penalty}, {args.folds})")
        if args.output.suffix != ".skops":
            raise InvalidInput(f"-o {args.output}: the model file must end in .skops")
        check_output_path(args.output, "-o")
        from perception.contact.model_io import save_contact_model
        from perception.contact.training import train_contact_classifier

        data = self.collect(args)
        wrenches, labels = data[0], data[1]
        groups = data[2] if len(data) > 2 else None  # a source may say which samples belong together
        report = train_contact_classifier(wrenches, labels, args.sigma, penalty, args.folds, args.seed, groups=groups)
        print(f"RBF SVM: sigma {args.sigma:g}, C {penalty:g}", file=self.out)
        save_contact_model(args.output, report.model)
        print(report.summary(), file=self.out)
        print(f"written {args.output}", file=self.out)
        return EXIT_OK

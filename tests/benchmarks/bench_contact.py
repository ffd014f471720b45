"""Benchmark: the contact gate's fast path against scikit-learn's ``SVC.predict``.

Run: ``.venv/bin/python tests/benchmarks/bench_contact.py [--quick]``. Prints per-sample times
and the ratio against ``SVC.predict`` on one sample, measured in this process (no absolute
limits), and the agreement of the two on 10 000 wrenches. ``--quick`` (the test suite's mode):
1000 wrenches and a tenth of the repetitions, every code path.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from perception.contact import train_contact_classifier, wrench_features
from perception.contact.synthetic import synthetic_contact_samples


def per_call_us(function, argument, repeats: int) -> float:
    """Median over 5 rounds of the mean time per call, microseconds."""
    rounds = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            function(argument)
        rounds.append((time.perf_counter() - start) / repeats * 1e6)
    return float(np.median(rounds))


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark (``quick``: fewer wrenches and repetitions), print details, return rows."""
    scale = 10 if quick else 1
    wrenches, labels = synthetic_contact_samples(200, seed=1)
    report = train_contact_classifier(wrenches, labels)
    model = report.model
    gate = model.fast_gate()
    print(f"model: {report.support_vectors} support vectors, 5-fold CV accuracy {report.cv_accuracy:.3f}")
    test, _ = synthetic_contact_samples(10_000 // scale, seed=7)
    fast = np.array([gate(w) for w in test])
    svc = model.svc_.predict(wrench_features(test, model.normalizers_))
    print(f"agreement with SVC.predict on {len(test)} wrenches: {np.mean(fast == svc) * 100:.2f} % "
          f"({int(np.sum(fast != svc))} differ)")
    wrench = test[0]
    features = wrench_features(wrench, model.normalizers_)
    svc_us = per_call_us(model.svc_.predict, features, 500 // scale)
    model_us = per_call_us(lambda w: model.predict(w.reshape(1, 6)), wrench, 500 // scale)
    fast_us = per_call_us(gate, wrench, 20_000 // scale)
    decision_us = per_call_us(gate.decision, wrench, 20_000 // scale)
    print(f"SVC.predict, one sample (features precomputed): {svc_us:8.2f} us  (baseline)")
    print(f"ContactClassifier.predict, one wrench:          {model_us:8.2f} us  ratio {model_us / svc_us:6.3f}")
    print(f"FastContactGate(wrench):                         {fast_us:8.2f} us  ratio {fast_us / svc_us:6.3f}  "
          f"({svc_us / fast_us:.0f}x faster)")
    print(f"FastContactGate.decision(wrench):                {decision_us:8.2f} us  ratio {decision_us / svc_us:6.3f}")
    return [
        ("fast gate / SVC.predict (1 sample)", f"{fast_us / svc_us:.3f} ({fast_us:.1f} us vs {svc_us:.0f} us)", "<= 10 us"),
        (f"fast gate agreement ({len(test)} wrenches)", f"{np.mean(fast == svc) * 100:.2f} %", "100 %"),
        ("contact CV accuracy (synthetic, 200)", f"{report.cv_accuracy:.3f}", "0.88-0.94 (literature)"),
    ]


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])

"""Evaluation: score perception configurations the way the paper does (Tables I–III), and more.

- :mod:`~plantorv.evaluation.markers` — the ArUco marker map (``aruco-paper`` preset, per-dataset ``aruco.yaml``)
- :mod:`~plantorv.evaluation.aruco` / :mod:`~plantorv.evaluation.edges` — marker image → reference per frame
- :mod:`~plantorv.evaluation.groundtruth` — the synthetic world's ground truth as a reference
- :mod:`~plantorv.evaluation.reference` — the reference JSON (one file per frame id)
- :mod:`~plantorv.evaluation.tags` — tag normalisation, aliases, ignored tags
- :mod:`~plantorv.evaluation.matching` / :mod:`~plantorv.evaluation.metrics` — paper and one-to-one matching,
  recall, precision, position, depth and grasp errors
- :mod:`~plantorv.evaluation.runs` / :mod:`~plantorv.evaluation.evaluate` — cached runs over a dataset
- :mod:`~plantorv.evaluation.tables` — CSV, markdown and LaTeX in the paper's layout
- :mod:`~plantorv.evaluation.simscore` — one perceived scene scored against a synthetic frame's ground truth

Only :mod:`~plantorv.evaluation.perceivers` imports the perception layer; nothing but the CLI imports this
package. Reproduce the synthetic tables with::

    plantorv sim render --scenes 151 --seed 1 --out synth
    plantorv evaluate synth --out results --ablation depth-method       # ArUco references (Tables II, III)
    plantorv evaluate synth --out results-gt --reference ground-truth   # exact ground truth instead
"""

"""Studies built on the simulator: the paper's Section V study, parameter sweeps, the paper's
comparison under realistic sensing, the reproduction audit and the verification of the RC's
certificate.

The paper study, ``rotorsmc study paper`` (:mod:`rotorsmc.studies.paper`)::

    paper.setup         the study's controllers and the paper scenario with its options
    paper.claims        the paper's four claims and the rules that check them
    paper.sensitivity   the headline metrics across random-torque readings and seeds
    paper.report        the content of the study's files (Table 3, readings, CSV, report)
    paper.run           run_study: runs, files, report

Sweeps, ``rotorsmc sweep`` (:mod:`rotorsmc.studies.sweep`)::

    sweep.spec          the sweep file, validated into a SweepSpec
    sweep.expand        the runs of a spec: ids, seeds, scenarios
    sweep.run           run_sweep: in process or on Dask, resumable Parquet parts
    sweep.summary       summary statistics and summary.md
    sweep.plots         box plots and metrics against each axis

The paper's comparison under realistic sensing, ``rotorsmc study robustness``
(:mod:`rotorsmc.studies.robustness`)::

    robustness.setup    the three sensing sweeps (package data) and the study's options
    robustness.report   robustness.json's cells and claims per level, report.md's blocks
    robustness.run      run_robustness: each sweep resumable in its folder, then the report

The reproduction audit, ``rotorsmc audit paper`` (:mod:`rotorsmc.studies.audit`)::

    audit.space         the paper's unstated choices, their ranges, a reading flown
    audit.score         a reading's twelve Table 3 cells, score, energies and claims
    audit.run           run_audit: space-filling then refinement, chunks, resumable parts
    audit.report        audit.parquet, audit.md, figures, best.toml; cited by the study

The certificate checked on flights, ``rotorsmc verify`` (:mod:`rotorsmc.studies.verify`)::

    verify.flight       one flight checked against its certificates
    verify.monte_carlo  seeds x disturbance scales, resumable parts
    verify.run          run_verify: the flight, the Monte Carlo, the files
    verify.report       verify.md and verify.json
    verify.plots        the figures

Shared by them: ``document`` (blocks rendered to Markdown and self-contained HTML). The
certificate itself is :mod:`rotorsmc.design.certificate`.

This package and its subpackages import none of their modules on their own.
"""

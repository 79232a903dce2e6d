"""Studies built on the simulator: the paper's Section V study, parameter sweeps and the
reproduction audit.

The paper study (``rotorsmc study paper``)::

    study_setup     the study's controllers and the paper scenario with its options
    claims          the paper's four claims and the rules that check them
    sensitivity     the headline metrics across random-torque readings and seeds
    document        blocks rendered to Markdown and self-contained HTML
    paper_report    the content of the study's files (Table 3, readings, CSV, report)
    paper_study     run_study: runs, files, report

Sweeps (``rotorsmc sweep``)::

    sweep_spec      the sweep file, validated into a SweepSpec
    sweep_expand    the runs of a spec: ids, seeds, scenarios
    sweep_run       run_sweep: in process or on Dask, resumable Parquet parts
    sweep_summary   summary statistics and summary.md
    sweep_plots     box plots and metrics against each axis

The reproduction audit (``rotorsmc audit paper``)::

    audit_space     the paper's unstated choices, their ranges, a reading flown
    audit_score     a reading's twelve Table 3 cells, score, energies and claims
    audit_run       run_audit: space-filling then refinement, chunks, resumable parts
    audit_report    audit.parquet, audit.md, figures, best.toml; cited by the study

:mod:`rotorsmc.study` and :mod:`rotorsmc.sweep` re-export the public names of these modules.
This package imports none of them on its own.
"""

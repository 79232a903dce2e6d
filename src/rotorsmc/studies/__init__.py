"""Studies built on the simulator: the paper's Section V study and parameter sweeps.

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

:mod:`rotorsmc.study` and :mod:`rotorsmc.sweep` re-export the public names of these modules.
This package imports none of them on its own.
"""

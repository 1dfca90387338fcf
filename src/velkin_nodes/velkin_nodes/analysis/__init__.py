"""The analysis of recorded bags: the library behind `velkin analyze` (velkin_nodes.commands.analyze, which only
parses the options and chooses between one bag and a fleet), usable from Python as well.

- ``bag_paths``: the BAG arguments (bag directories, .mcap files, directories of bags, globs) -> bag paths.
- ``bag``: one bag -> (RecordingSummary, info, Robot): ``analyse_bag`` with ``BagOptions``, streaming the
  JointStates in chunks through velkin_core.recording.RecordingAnalyzer.
- ``single``: `velkin analyze BAG`: the readable summary, --json, and --out through ``report``.
- ``report`` and ``plots``: one bag's report.md and its PNG plots.
- ``fleet``: several bags as one Dask job (one task per bag, on this machine or a cluster); ``fleet_rows``: what a
  task sends back; ``fleet_report`` and ``fleet_plots``: the fleet's JSON, table, fleet.md and plots.
- ``formatting``: the one number formatter and the Markdown tables of every report.

Importing the package imports none of them: Dask is imported with ``fleet`` only, Matplotlib with ``report``.
"""

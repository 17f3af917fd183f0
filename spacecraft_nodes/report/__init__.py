"""`spacecraft report`: the source report's numbers and figures beside this testbed's.

* :mod:`.reference` -- the table of the report's values (``reference.yaml``) and the verdicts;
* :mod:`.measure` -- one measurement per entry, from the cores and the layers' numpy loops;
* :mod:`.figures` -- the figures only the report draws (step responses per axis, the lc sweep);
* :mod:`.graph_runs` -- the report campaign (the same scenarios as node graphs);
* :mod:`.writer` -- ``report.md`` + ``figures/`` + ``report.json``; :mod:`.cli` the command.
"""

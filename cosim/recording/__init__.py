"""What a run writes and how: Parquet tables in row groups (``writer``), the run folder and its
run.json (``run_folder``), what an engine calls (``recorder``), a sample's true measures
(``observer``), the files cosim wrote and the writer's lock (``folders``), the tables' schemas
(``schema``), provenance, a sweep's streamed summary (``sweep_summary``), and the signals held
back while files must change together (``signals``)."""

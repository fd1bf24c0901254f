"""Running: one run into its folder (``runner``), the folder rules (``folder_rules``), the memory a
run needs (``capacity``), sweeps (``sweep_file``: sweep files and their expansion; ``sweep``: the
``Sweep`` and its phases; ``outcomes``: what a finished run's summary row says), the benchmark
(``bench``) and the guard against a sweep started from an unguarded main script
(``main_guard``)."""

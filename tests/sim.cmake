# Tests of the dataset format, scenario files, the simulated world and the dataset generator.
tg_test(dataset LIBS tg_io LABELS sim io TIMEOUT 60)

# tg_io: the file formats (the episode record and its schema, checked output files, the
# dataset format).
tg_test(episode_record LIBS tg_io)
tg_test(output LIBS tg_io)
tg_test(episode_schema LIBS tg_io)
tg_test(dataset LIBS tg_io LABELS sim io TIMEOUT 60)

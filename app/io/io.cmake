# dataset.yaml is read with the strict YAML loader of tg_config (duplicate keys, second
# documents and empty files refused as in every other YAML the program reads).
target_link_libraries(tg_io PRIVATE tg_config)

# nothing here
# expect: {file}:1:1: expected a mission (a mapping with name, version, root, ...), found an empty document

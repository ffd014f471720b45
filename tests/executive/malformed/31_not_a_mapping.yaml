- name: list_instead
- version: 1
# expect: {file}:1:1: expected a mission (a mapping with name, version, root, ...), found [{"name": "list_instead"}, {"version": 1}]

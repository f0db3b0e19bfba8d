"""Values as JSON gives them back: what records store and compare."""


def jsonable(value):
  """Tuples as lists, recursively (what JSON gives back)."""
  if isinstance(value, (list, tuple)):
    return [jsonable(v) for v in value]
  if isinstance(value, dict):
    return {k: jsonable(v) for k, v in value.items()}
  return value

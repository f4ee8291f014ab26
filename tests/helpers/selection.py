"""What a module-scoped fixture may prepare up front: only what this session will run."""


def selected_values(request, param: str) -> list:
    """The values of parameter ``param`` of the requesting module's tests that this session
    runs (after -k, -m and node ids), in collection order."""
    values = (item.callspec.params[param] for item in request.session.items
              if item.module is request.module and param in getattr(
                  getattr(item, "callspec", None), "params", {}))
    return list(dict.fromkeys(values))

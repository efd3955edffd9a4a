"""The planning service (extra ``serve``): ``binpick serve`` keeps the model and kernels warm and
answers ``POST /plan`` with the JSON of ``binpick plan --json``.

- :mod:`binpick.serve.schema`   the request and response bodies (they make the OpenAPI schema)
- :mod:`binpick.serve.service`  planners, sessions and admission, without HTTP
- :mod:`binpick.serve.app`      the FastAPI application and ``run_server``
- :mod:`binpick.serve.client`   a small client on the standard library (no extra needed)
"""

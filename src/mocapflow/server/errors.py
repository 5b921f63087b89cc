"""API errors: one exception type carrying an HTTP status, and JSON error bodies.

Every refusal is ``{"error": "<one line>"}``, plus ``"problems"`` (node, pin,
message) where a graph is concerned.
"""

from __future__ import annotations

from typing import Any

from starlette.responses import JSONResponse

__all__ = ["ApiError", "error_response", "problem_dicts"]


class ApiError(Exception):
    """Refuse a request with ``status`` and a one-line ``message``."""

    def __init__(self, status: int, message: str, problems: list | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.problems = problems


def problem_dicts(problems: list) -> list[dict]:
    """Problems (``Problem`` objects or dicts) as ``{"node", "pin", "message"}`` dicts.

    Parameters
    ----------
    problems : list of Problem or dict
        A graph's problems.

    Returns
    -------
    list of dict
    """
    out = []
    for p in problems:
        if isinstance(p, dict):
            out.append({"node": p.get("node"), "pin": p.get("pin"), "message": str(p.get("message", p))})
        else:
            out.append({"node": getattr(p, "node", None), "pin": getattr(p, "pin", None),
                        "message": str(getattr(p, "message", p))})
    return out


def error_response(status: int, message: str, problems: list | None = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    """The JSON error reply of the API: ``{"error": first line of message, "problems": [...]}``.

    Parameters
    ----------
    status : int
        The HTTP status.
    message : str
        What went wrong; only its first line is sent.
    problems : list, optional
        A graph's problems (``Problem`` objects or dicts), sent as ``{"node", "pin", "message"}``.
    headers : dict, optional
        Further response headers.

    Returns
    -------
    JSONResponse
    """
    body: dict[str, Any] = {"error": (message.splitlines() or [""])[0]}
    if problems is not None:
        body["problems"] = problem_dicts(problems)
    return JSONResponse(body, status_code=status, headers=headers)

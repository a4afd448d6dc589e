"""Python client of kr210ctl serve's control plane (API v1). See kr210.client."""

from .client import ApiError, Client, JobFailed, Jog

__all__ = ["ApiError", "Client", "JobFailed", "Jog"]

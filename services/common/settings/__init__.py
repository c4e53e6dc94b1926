"""One module per service's section of the configuration; services/common/config.py composes and loads them."""

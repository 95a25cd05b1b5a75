"""Access control for the routers: who may publish on which key, generated from the registry
(``surrogate acl generate``); credentials and TLS certificates for a deployment. See
``docs/deployment.md``."""

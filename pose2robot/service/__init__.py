"""HTTP service and operator web page: ``create_app(ServiceConfig(...), estimator=...)`` (app.py),
run by ``pose2robot serve``. See docs/service.md."""

"""A Sphinx extension of the course site: leave out thebe, which Jupyter Book always loads.

The site has no live code cells (launch_buttons.thebe is false), yet sphinx-thebe 0.3.1 adds its script and,
twice, a config line (`const THEBE_JS_URL = ...`), which throws "Identifier 'THEBE_JS_URL' has already been
declared" on every page. Both go; nothing else does.
"""


def drop_thebe(app, pagename, templatename, context, doctree):
    def thebe(js):
        return "thebe" in str(getattr(js, "filename", "") or "") or "THEBE_JS_URL" in str(
            getattr(js, "attributes", {}).get("body", ""))
    context["script_files"] = [js for js in context.get("script_files", []) if not thebe(js)]


def setup(app):
    app.connect("html-page-context", drop_thebe, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

"""Helpers shared by the bench report scripts."""


def cpu_model():
    """The CPU's model name from /proc/cpuinfo, or "unknown"."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def replace_section(path, section, text):
    """Replaces the markdown section headed `section` in `path` by `text` (appends it when the
    heading is absent), keeping one blank line before the next `## ` heading."""
    with open(path) as fh:
        doc = fh.read()
    start = doc.find(section + "\n")
    if start < 0:
        doc = doc.rstrip("\n") + "\n\n" + text
    else:
        end = doc.find("\n## ", start + len(section))
        if end >= 0:
            sep = "" if text.endswith("\n\n") else "\n"
            doc = doc[:start] + text + sep + doc[end + 1:]
        else:
            doc = doc[:start] + text
    with open(path, "w") as fh:
        fh.write(doc)

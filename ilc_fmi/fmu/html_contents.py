"""The contents list at the top of an FMU's documentation page."""


def contents_list(sections):
    """A nested list linking `sections`, (id, title, level 2 or 3) in page order: a level-3 section under the
    level-2 one before it."""
    items, nested = [], False
    for anchor, title, level in sections:
        if level == 3 and not nested:
            items[-1] = items[-1].removesuffix("</li>") + "\n<ul>"
            nested = True
        elif level == 2 and nested:
            items.append("</ul></li>")
            nested = False
        items.append(f'<li><a href="#{anchor}">{title}</a></li>')
    return "<nav><h2>Contents</h2>\n<ul>\n" + "\n".join(items + ["</ul></li>"] * nested) + "\n</ul></nav>"

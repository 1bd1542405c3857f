"""MkDocs hooks of the documentation site (mkdocs.yml: `hooks`).

docs/interfaces.md is read on GitHub as well as on the site. In a GitHub table a `|` inside a
code span must be written `\\|`, while Python-Markdown's tables leave code spans whole and
would print the backslash: the site gets the plain `|`.
"""


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri == "interfaces.md":
        return markdown.replace("\\|", "|")
    return markdown

"""The panel titles of a figure, as the figure tests read them."""


def panel_titles(fig) -> list[str]:
    return [a.get_title(loc="left") for a in fig.axes]

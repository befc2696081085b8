"""The hardware layer: the component catalog, layouts, designs, endurance and the battery's charge."""

"""What a person looks at: the figures and GIF (``render``) and the HTML viewer. Imports
everything below it (``core`` … ``evaluate``)."""

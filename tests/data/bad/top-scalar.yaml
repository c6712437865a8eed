just a line of text

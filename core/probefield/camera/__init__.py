"""What a camera capture is and the pixel maths on it, below everything that uses captures."""

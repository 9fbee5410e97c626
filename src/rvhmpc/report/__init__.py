"""Reports: the tube report (text) and the landing report (Fig. 7-9 and a summary)."""

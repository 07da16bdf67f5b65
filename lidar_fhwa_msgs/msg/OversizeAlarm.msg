# One dimension over a legal limit.

string dimension                  # "length", "width" or "height"
string profile                    # limit profile, e.g. "us_federal", "california"
float32 measured                  # m
float32 limit                     # m
float32 margin                    # m, measurement uncertainty the alarm allowed for

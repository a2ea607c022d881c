			<element_data data="effective stress;sx;sy;sz;sxy;syz;sxz" file="$file" elem_set="$elem_set" delim=","/>

			<surface_data data="contact area" file="$file" surface="$surface"/>

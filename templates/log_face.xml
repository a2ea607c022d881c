			<face_data data="contact pressure;contact gap" file="$file" surface="$surface" delim=","/>
